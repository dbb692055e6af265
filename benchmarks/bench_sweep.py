"""Benchmark: a sweep of sections on a local Dask cluster, 1 worker against 2.

    python benchmarks/bench_sweep.py [--repeat 3] [--heights 4] [--tilts 4] [--points 200]

The Gough-Stewart example's atlas: heights platform.z = 0.8:1.6:H times tilts
platform.orientation = rot(x, 10*deg:40*deg:T), H x T sections, each traced with
--points seeds. For 1 and then 2 worker processes (one thread each), the script
starts a LocalCluster as ``mbslc sweep`` does (imports warmed on every worker), then
times the sweep itself (from submitting the sections to the last result; no cache)
--repeat times, and prints the median, the sections' own trace times and the ratio
1 worker / 2 workers. Goal on a 2-core machine: a ratio of at least 1.7. It also runs
the whole command once on 2 workers (start-up of the cluster included). The script
imports mbsl from the checkout it lives in.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _timing import ROOT, run  # benchmarks/ is the script's folder, on sys.path

sys.path.insert(0, str(ROOT))

from mbsl import sweep  # noqa: E402
from mbsl.driver import compile_file  # noqa: E402
from mbsl.passes import Options  # noqa: E402

GS = ROOT / "examples" / "gough_stewart.mbs"
GOAL = 1.7


def jobs(heights: int, tilts: int, points: int):
    system = compile_file(str(GS), Options())
    flags = [f"platform.z = 0.8:1.6:{heights}",
             f"platform.orientation = rot(x, 10*deg:40*deg:{tilts})"]
    axes = [sweep.parse_axis(t, system, f"--section {k}") for k, t in enumerate(flags, 1)]
    text = GS.read_text(encoding="utf-8")
    out = [sweep.Job(text, str(GS), tuple(a.sections[k] for a, k in zip(axes, cell)),
                     points=points)
           for cell in sweep.grid(axes)]
    digest = sweep.system_digest(system)
    return flags, out, [sweep.job_key(digest, j) for j in out]


def timed(workers: int, todo, keys, repeat: int) -> tuple[list[float], float]:
    """Sweep wall times on a fresh LocalCluster of that many workers, and the summed
    trace seconds of the sections (their own clocks, on the workers)."""
    client, cluster, _ = sweep.connect(workers, None)
    walls, traced = [], 0.0
    try:
        for _ in range(repeat):
            results = {}
            start = time.perf_counter()
            sweep.run_jobs(client, todo, keys, sweep.Cache(None),
                           lambda i, r, cached: results.__setitem__(i, r))
            walls.append(time.perf_counter() - start)
            bad = [i for i, r in results.items() if "error" in r]
            if bad or len(results) != len(todo):
                first = results[bad[0]]["error"] if bad else "missing results"
                sys.exit(f"sections failed: {[i + 1 for i in bad]}; the first:\n{first}")
            traced = sum(r["seconds"] for r in results.values())
    finally:
        client.close()
        cluster.close()
    return walls, traced


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--heights", type=int, default=4)
    p.add_argument("--tilts", type=int, default=4)
    p.add_argument("--points", type=int, default=200)
    p.add_argument("--no-fail", action="store_true", help="exit 0 even if the goal is missed")
    args = p.parse_args()
    flags, todo, keys = jobs(args.heights, args.tilts, args.points)
    n = len(todo)
    print(f"Gough-Stewart atlas: {args.heights} heights x {args.tilts} tilts = {n} sections, "
          f"--points {args.points}, {args.repeat} runs each")
    print("| workers | median sweep s | runs s | sections' trace s (sum) |")
    print("|---|---|---|---|")
    med = {}
    for workers in (1, 2):
        walls, traced = timed(workers, todo, keys, args.repeat)
        med[workers] = statistics.median(walls)
        print(f"| {workers} | {med[workers]:.1f} | {', '.join(f'{w:.1f}' for w in walls)} | "
              f"{traced:.1f} |")
    ratio = med[1] / med[2]
    print(f"ratio 1 worker / 2 workers: x{ratio:.2f} (goal >= x{GOAL})")
    with tempfile.TemporaryDirectory() as folder:
        wall, cpu, out = run(["sweep", str(GS), "--section", flags[0], "--section", flags[1],
                              "--points", str(args.points), "--workers", "2", "--no-cache",
                              "-q", "--plot", "platform.x,platform.y",
                              "--csv", str(Path(folder) / "s.csv"),
                              "-o", str(Path(folder) / "s.png")])
    print(f"whole command on 2 workers (cluster start-up included): {wall:.1f} s wall, "
          f"{cpu:.1f} s CPU (the command and its workers); {out.strip()}")
    return 0 if ratio >= GOAL or args.no_fail else 1


if __name__ == "__main__":
    sys.exit(main())
