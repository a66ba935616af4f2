#!/usr/bin/env bash
# Fly the demo scenario in lockstep (SITL + companion in rates mode, engaged) with two mavftc
# binaries and compare what each SITL and companion reported. Used to show that a
# restructuring left the closed loop bit-identical.
# Usage: scripts/lockstep-compare.sh OLD_BIN NEW_BIN [SIM_S]
set -euo pipefail
old="$1"; new="$2"; sim_s="${3:-24}"
here="$(cd "$(dirname "$0")/.." && pwd)"
fly() { # bin dir port
  local bin="$1" dir="$2" port="$3"
  mkdir -p "$dir"
  "$bin" sitl --listen "udpin:127.0.0.1:$port" --lockstep --duration "$sim_s" --seed 5 \
    --scenario "$here/sitl/scenarios/demo.toml" --summary-json "$dir/sitl.json" 2>"$dir/sitl.err" &
  local sp=$!
  "$bin" run --connect "udpout:127.0.0.1:$port" --mode rates --set companion.engage=true \
    --set companion.reference_from_boot=true --summary-json "$dir/run.json" 2>"$dir/run.err" &
  local cp=$!
  wait "$sp"; kill -INT "$cp"; wait "$cp" || true
}
tmp="$(mktemp -d)"
fly "$old" "$tmp/old" 14611
fly "$new" "$tmp/new" 14612
python3 - "$tmp" <<'PY'
import json, sys
t = sys.argv[1]
# Wall-clock and host-dependent keys are not part of the flight; neither are the counts of
# messages paced by the wall clock (heartbeats at 1 Hz, reports at companion.status_rate_hz),
# which differ between two runs of the same binary.
skip = ("wall", "latency", "speed", "real_time", "cpu", "elapsed")
paced = {"messages_in", "messages_out", "frames_ok", "status_sent"}
def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items()
                if k not in paced and not any(s in k for s in skip)}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o
def shared(a, b, path, new):
    """a and b restricted to the keys both have; keys only the new binary reports are listed."""
    if isinstance(a, dict) and isinstance(b, dict):
        new += [f"{path}{k}" for k in b if k not in a]
        keys = [k for k in a if k in b]
        return ({k: shared(a[k], b[k], f"{path}{k}.", new)[0] for k in keys},
                {k: shared(a[k], b[k], f"{path}{k}.", new)[1] for k in keys})
    return a, b
ok = True
for f in ("sitl.json", "run.json"):
    new = []
    a, b = shared(strip(json.load(open(f"{t}/old/{f}"))), strip(json.load(open(f"{t}/new/{f}"))), "", new)
    same = a == b
    ok &= same
    print(f"{f}: {'identical' if same else 'DIFFERENT'} on the keys both report "
          f"({len(json.dumps(a))} bytes compared)")
    if new:
        print(f"  only the new binary reports: {', '.join(sorted(set(new)))}")
    if not same:
        for k in sorted(a):
            if a.get(k) != b.get(k):
                print(f"  {k}: {a.get(k)} | {b.get(k)}")
sys.exit(0 if ok else 1)
PY
