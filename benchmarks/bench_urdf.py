"""Benchmark: real robots from their URDF files, imported, compiled and traced.

    python benchmarks/bench_urdf.py [--compile-runs 5] [--trace-runs 3] [--only NAME,...]

For each robot in tests/urdf/ (UR5, Franka Panda, SO-100, Kinova Gen2, a double
pendulum), ``python -m mbsl.cli ROBOT.urdf [--tip L] -o TMP.cuik`` is run
--compile-runs times (interpreter start, reading and checking the XML, the MBSL text,
lowering, the rank conditions, writing the file: the whole process), and
``python -m mbsl.cli trace ROBOT.urdf --section ... -o TMP.png -q`` with the joints
but two fixed (three for the 7-joint Panda) --trace-runs times: one section of the
singular set, a set of curves. The table gives the system's size and the median wall
and CPU (user + system) times. Goals: import and compile under 2 s, each section's
trace under 10 s. The script imports mbsl from the checkout it lives in.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
from pathlib import Path

from _timing import ROOT, medians, run  # benchmarks/ is the script's folder, on sys.path

URDF = ROOT / "tests" / "urdf"

# robot -> (file, --tip or None, the section: joints held, the rest free)
ROBOTS = {
    "ur5": ("ur5_joint_limited_robot.urdf", None,
            "shoulder_pan_joint = 0.3, shoulder_lift_joint = -1, wrist_1_joint = 0.5, "
            "wrist_3_joint = 0.2"),
    "panda": ("panda.urdf", "panda_link7",
              "panda_joint1 = 0.2, panda_joint3 = -0.4, panda_joint5 = 0.1, panda_joint7 = 0.5"),
    "so100": ("so100.urdf", "gripper", "shoulder_pan = 0.2, elbow_flex = -1, wrist_roll = 0.3"),
    "kinova": ("kinova.urdf", None,
               "j2s6s200_joint_1 = 0.3, j2s6s200_joint_2 = 2.5, j2s6s200_joint_4 = 0.5, "
               "j2s6s200_joint_6 = 0.2"),
    "double_pendulum": ("double_pendulum.urdf", None, ""),
}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--compile-runs", type=int, default=5)
    p.add_argument("--trace-runs", type=int, default=3)
    p.add_argument("--only", default="", help="comma-separated robot names")
    args = p.parse_args()
    names = [n for n in args.only.split(",") if n] or list(ROBOTS)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            file, tip, section = ROBOTS[name]
            src = str(URDF / file)
            extra = ["--tip", tip] if tip else []
            out = os.path.join(tmp, f"{name}.cuik")
            compiled = [run([src, *extra, "-o", out]) for _ in range(args.compile_runs)]
            header = Path(out).read_text(encoding="utf-8").split("\n")[1]
            m = re.search(r"(\d+) equations in (\d+) variables", header)
            picture = os.path.join(tmp, f"{name}.png")
            cut = ["--section", section] if section else []
            traced = [run(["trace", src, *extra, *cut, "-o", picture, "-q"])
                      for _ in range(args.trace_runs)]
            m2 = re.search(r"(\d+) points", traced[-1][2])
            rows.append((name, m.group(1), m.group(2), *medians(compiled), *medians(traced),
                         m2.group(1) if m2 else "?"))
            print(f"{name}: done", file=sys.stderr)
    print(f"import + compile: median of {args.compile_runs}, trace of one section: median "
          f"of {args.trace_runs}; whole process, seconds")
    print("| robot | equations | variables | compile wall | compile CPU | trace wall "
          "| trace CPU | traced points |")
    print("|---|---|---|---|---|---|---|---|")
    for name, ne, nv, cw, cc, tw, tc, pts in rows:
        print(f"| {name} | {ne} | {nv} | {cw:.2f} | {cc:.2f} | {tw:.1f} | {tc:.1f} | {pts} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
