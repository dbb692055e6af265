"""Benchmark: whole-process time of ``mbslc trace`` on the 3R arm and the 6-UPS.

    python benchmarks/bench_trace.py [--runs 3] [--only three_r,gough_stewart_ups,...]
                                     [--points 200] [--step 0.05] [--picture]

Runs ``python -m mbsl.cli trace examples/CASE.mbs -q --points N --step H`` RUNS times per
case (a fresh interpreter each time: imports, compilation, evaluation set-up, seeds,
continuation and, with --picture, the PNG are all counted) and prints the median wall
and CPU times. The cases are issue 16's: ``three_r`` (goal: under 1.5 s of CPU without
a picture) and the 6-UPS Gough-Stewart from leg bodies (goal: under 10 s), as the
example is (``gough_stewart_ups``: each leg lowered as its length, 29 equations in 30
variables) and with its legs' joints kept (``gough_stewart_ups_joints``: the example
with the platform allowed down to z = 0.2, where a leg can reach its universal joint's
lock; 113 equations in 114 variables).

"Comparable to CUIK's SIGMA = 0.05": CUIK returns boxes of side at most SIGMA
along the solution curves; here consecutive traced points are at most
--step = 0.05 apart in the space of all variables, hence in the (x, y)
projection as well. For scale, CUIK's documentation gives about 200 s and
4,800 boxes for the 3R arm. The figures are the machine's: on a shared or
loaded machine wall time exceeds CPU time, so both are printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

from _timing import ROOT, medians, run  # benchmarks/ is the script's folder, on sys.path

CASES = ("three_r", "gough_stewart_ups", "gough_stewart_ups_joints")
#: a case that is an example with one piece of its text replaced: (example, old, new)
VARIANTS = {"gough_stewart_ups_joints": ("gough_stewart_ups", "platform.z in [0.7, 2.5]",
                                         "platform.z in [0.2, 2.5]")}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--only", default=",".join(CASES),
                   help="comma-separated cases (default: %(default)s)")
    p.add_argument("--points", type=int, default=200)
    p.add_argument("--step", type=float, default=0.05)
    p.add_argument("--picture", action="store_true", help="also write the PNG (-o)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.only.split(","):
            path = f"examples/{case}.mbs"
            if case in VARIANTS:
                example, old, new = VARIANTS[case]
                text = (ROOT / "examples" / f"{example}.mbs").read_text()
                if old not in text:
                    sys.exit(f"bench_trace: {old!r} is no longer in examples/{example}.mbs")
                path = os.path.join(tmp, f"{case}.mbs")
                with open(path, "w") as f:
                    f.write(text.replace(old, new))
            command = ["trace", path, "-q", "--points", str(args.points),
                       "--step", str(args.step)]
            if args.picture:
                command += ["-o", os.path.join(tmp, f"{case}.png")]
            results = [run(command) for _ in range(args.runs)]
            wall, cpu = medians(results)
            cpus = [c for _, c, _ in results]
            print(results[-1][2].strip())
            print(f"{case}: whole process, {args.runs} runs: median wall {wall:.2f} s; "
                  f"median CPU {cpu:.2f} s (min {min(cpus):.2f}, max {max(cpus):.2f}); "
                  f"{os.cpu_count()} cores")
    print("CUIK branch-and-prune, the 3R arm, SIGMA = 0.05 (its documentation): about 200 s, "
          "4,800 boxes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
