"""Every .world file of CuikSuite's examples through mbslc: imports and checks, overconstrained
flagged, located error (by construct), or traceback (must be 0).

    python benchmarks/world_corpus.py CUIKSUITE   # a checkout, or a folder holding examples/
    MBSL_CUIKSUITE=... python benchmarks/world_corpus.py

The files are CuikSuite's (GPLv3): read in place, never copied.
"""

from __future__ import annotations

import collections
import os
import re
import sys
import time
import traceback
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from mbsl.driver import compile_file  # noqa: E402
from mbsl.errors import MbslError  # noqa: E402
from mbsl.report import check_report, degeneracy_report  # noqa: E402

CONSTRUCTS = [
    ("[INCLUDE] of a file missing from the checkout", "cannot open the included file"),
    ("[INCLUDE] cycle", "[INCLUDE] cycle"),
    ("[INCLUDE]", "[INCLUDE]"), ("[EQUATIONS]", "[EQUATIONS]"), ("crevolute", "crevolute"),
    ("tensegrity (spring, cable)", "tensegrity"), ("in_patch", "in_patch"),
    ("a patch's corners", "patch"),
    ("spherical range", "range of a spherical"), ("universal range", "range of a universal"),
    ("mesh vertex as a point", "vertex number"), ("a loop that cannot close", "closes a loop"),
    ("a range of one value", "is one value"), ("not connected", "connected to nothing"),
    ("parameter()", "parameter("), ("bound needed", "bound "),
    ("an unnamed sph_sph (CuikSuite's reader refuses it too)", "joint needs a name"),
]


def main(argv) -> int:
    root = Path(argv[1] if len(argv) > 1 else os.environ.get("MBSL_CUIKSUITE", ""))
    files = sorted((root / "examples").rglob("*.world")) if root.name else []
    if not files:
        print("give a CuikSuite checkout (or MBSL_CUIKSUITE): no examples/**/*.world found")
        return 2
    counts = collections.Counter()
    by_construct = collections.Counter()
    rows = []
    t0 = time.time()
    for path in files:
        name = str(path.relative_to(root / "examples"))
        try:
            system = compile_file(str(path))
            numeric, _ = degeneracy_report(system)
            text = check_report(system, numeric, 0)
            over = any("overconstrained" in w.message for w in system.warnings) or \
                "redundant equations" in text
            kind = "overconstrained" if over else "ok"
            counts[kind] += 1
            rows.append((name, kind, ""))
        except MbslError as err:
            d = err.diagnostic
            located = d.span is not None
            construct = next((c for c, key in CONSTRUCTS if key in d.message), "other")
            counts["error"] += 1
            by_construct[construct if located else construct + " (unlocated)"] += 1
            rows.append((name, "error", f"{construct}: {d.message[:100]}"))
        except Exception:  # noqa: BLE001 - what this benchmark counts
            counts["traceback"] += 1
            rows.append((name, "traceback", traceback.format_exc().splitlines()[-1]))
    for name, kind, detail in rows:
        print(f"{kind:15} {name}  {detail}")
    print()
    print(f"{len(files)} files in {time.time() - t0:.0f} s")
    print("| outcome | files |")
    print("| --- | --- |")
    print(f"| imports and checks, no redundant equation | {counts['ok']} |")
    print(f"| imports and checks, overconstrained (flagged with its joints) | "
          f"{counts['overconstrained']} |")
    for c, n in by_construct.most_common():
        print(f"| located error: {c} | {n} |")
    print(f"| traceback | {counts['traceback']} |")
    return 0 if counts["traceback"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
