"""Benchmark: the spatial examples, compiled and traced, whole process.

    python benchmarks/bench_spatial.py [--compile-runs 5] [--trace-runs 3] [--only NAME,...]

For each spatial example (and the 6-UPS Gough-Stewart built from leg bodies; the PUMA
arm's section of four held joints),
``python -m mbsl.cli examples/NAME.mbs -o TMP.cuik`` is run --compile-runs
times and ``python -m mbsl.cli trace examples/NAME.mbs -o TMP.png -q`` (its
section: a curve) --trace-runs times, each in a fresh interpreter (imports,
compilation, lambdification, seeds, continuation, picture all counted). The
table gives the system's size and the median wall and CPU (user + system)
times; on a loaded machine the wall time exceeds the CPU time. The script
imports mbsl from the checkout it lives in.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
from pathlib import Path

from _timing import ROOT, medians, run  # benchmarks/ is the script's folder, on sys.path

EXAMPLES = ("gough_stewart", "gough_stewart_ups", "elbow_arm", "linear_delta", "rotary_delta",
            "three_rps", "puma_arm")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--compile-runs", type=int, default=5)
    p.add_argument("--trace-runs", type=int, default=3)
    p.add_argument("--only", default="", help="comma-separated example names")
    args = p.parse_args()
    names = [n for n in args.only.split(",") if n] or list(EXAMPLES)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            src = f"examples/{name}.mbs"
            out = os.path.join(tmp, f"{name}.cuik")
            compiled = [run([src, "-o", out]) for _ in range(args.compile_runs)]
            header = Path(out).read_text(encoding="utf-8").split("\n")[1]
            m = re.search(r"(\d+) equations in (\d+) variables", header)
            picture = os.path.join(tmp, f"{name}.png")
            traced = [run(["trace", src, "-o", picture, "-q"]) for _ in range(args.trace_runs)]
            m2 = re.search(r"(\d+) points, (\d+) components?", traced[-1][2])
            rows.append((name, m.group(1), m.group(2), *medians(compiled), *medians(traced),
                         m2.group(1) if m2 else "?"))
            print(f"{name}: done", file=sys.stderr)
    print(f"compile: median of {args.compile_runs}, trace: median of {args.trace_runs}; "
          "whole process, seconds")
    print("| example | equations | variables | compile wall | compile CPU | trace wall "
          "| trace CPU | traced points |")
    print("|---|---|---|---|---|---|---|---|")
    for name, ne, nv, cw, cc, tw, tc, pts in rows:
        print(f"| {name} | {ne} | {nv} | {cw:.2f} | {cc:.2f} | {tw:.1f} | {tc:.1f} | {pts} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
