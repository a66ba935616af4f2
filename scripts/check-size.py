#!/usr/bin/env python3
"""Size limits of the product's code (issue 10): no source file over 500 lines and no function
over 80 lines, outside tests (`#[cfg(test)]` modules, `tests/`, `benches/`) and generated code.

Usage: scripts/check-size.py [--top N]   (prints the largest files and functions; exit 1 on a
breach). Function extents are found by brace matching on lines with strings, chars and `//`
comments removed, which is exact for this code base's formatting (rustfmt)."""
import glob, re, sys

MAX_FILE, MAX_FN = 500, 80
ROOTS = ["crates/*/src/**/*.rs", "sitl/src/**/*.rs", "src/**/*.rs"]

def strip(line):
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])'", "''", line)
    return line.split("//")[0]

def scan(path):
    lines = open(path, encoding="utf-8").read().split("\n")
    end = len(lines)
    for i, l in enumerate(lines):
        if l.startswith("#[cfg(test)]"):
            end = i
            break
    code_lines = end
    fns = []
    i = 0
    while i < end:
        m = re.match(r"\s*(pub(\([a-z:]+\))? )?(const )?(async )?(unsafe )?fn (\w+)", lines[i])
        if m:
            depth, started, j = 0, False, i
            while j < end:
                s = strip(lines[j])
                depth += s.count("{") - s.count("}")
                started = started or "{" in s
                if (started and depth <= 0) or (not started and s.rstrip().endswith(";")):
                    break
                j += 1
            fns.append((j - i + 1, path, m.group(6), i + 1))
        i += 1
    return code_lines, fns

def main():
    top = int(sys.argv[sys.argv.index("--top") + 1]) if "--top" in sys.argv else 5
    files, fns = [], []
    for pat in ROOTS:
        for p in sorted(set(glob.glob(pat, recursive=True))):
            n, f = scan(p)
            files.append((n, p))
            fns += f
    files.sort(reverse=True)
    fns.sort(reverse=True)
    print(f"largest files (lines before any #[cfg(test)] module; limit {MAX_FILE}):")
    for n, p in files[:top]:
        print(f"  {n:5}  {p}")
    print(f"largest functions (lines; limit {MAX_FN}):")
    for n, p, name, line in fns[:top]:
        print(f"  {n:5}  {p}:{line} {name}")
    bad = [f for f in files if f[0] > MAX_FILE] + [f for f in fns if f[0] > MAX_FN]
    for b in bad:
        print("over the limit:", b, file=sys.stderr)
    sys.exit(1 if bad else 0)

main()
