"""What the benchmark scripts share: one mbslc run in a fresh interpreter, timed."""

from __future__ import annotations

import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(args: list[str]) -> tuple[float, float, str]:
    """python -m mbsl.cli ARGS from the checkout: (wall s, CPU s of the child, stdout);
    a failing run stops the benchmark with its stderr."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "mbsl.cli", *args], cwd=ROOT,
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"mbslc {' '.join(args)} failed:\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stdout


def medians(results) -> tuple[float, float]:
    """Median wall and CPU time of run() results."""
    return (statistics.median(w for w, _, _ in results),
            statistics.median(c for _, c, _ in results))
