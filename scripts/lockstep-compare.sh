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
ok = True
for f in ("sitl.json", "run.json"):
    a = strip(json.load(open(f"{t}/old/{f}"))); b = strip(json.load(open(f"{t}/new/{f}")))
    same = a == b
    ok &= same
    print(f"{f}: {'identical' if same else 'DIFFERENT'} ({len(json.dumps(a))} bytes compared)")
    if not same:
        for k in sorted(set(a) | set(b)):
            if a.get(k) != b.get(k):
                [print(f"  {k}.{j}: {a[k].get(j)} | {b[k].get(j)}") for j in sorted(set(a[k]) | set(b[k])) if a[k].get(j) != b[k].get(j)] if isinstance(a.get(k), dict) and isinstance(b.get(k), dict) else print(f"  {k}: {a.get(k)} | {b.get(k)}")
sys.exit(0 if ok else 1)
PY
