"""A stand-in for the CUIK solver, for the tests of ``mbslc solve``'s runner.

It is NOT a solver: it replays a real solution file made by the real
``cuik`` (one of tests/cuik-solutions/*.sol) the way ``cuik NAME``
writes one, so the runner's progress, interrupt and clean-up can be tested
where no CuikSuite is installed. Like ``cuik NAME`` it

- takes one argument, NAME, and reads NAME.cuik and NAME.param in the
  working folder (a missing one is an error, exit 1, as in cuik);
- writes NAME.sol there: the header, then the boxes one at a time, flushed
  (so a reader sees them appear), then the statistics.

Environment:

- FAKE_CUIK_REPLAY: the .sol file to replay (required);
- FAKE_CUIK_DELAY: seconds to wait before each box (default 0);
- FAKE_CUIK_PIDFILE: write the process id there (so a test can check the
  process is gone after an interrupt);
- FAKE_CUIK_EXIT: exit with this status after the header (a failing solver);
- FAKE_CUIK_CHECK_SIGMA: exit 3 unless NAME.param says SIGMA = this value.
"""

from __future__ import annotations

import os
import re
import sys
import time


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: cuik NAME", file=sys.stderr)
        return 1
    name = argv[1]
    for ext in (".cuik", ".param"):
        if not os.path.isfile(name + ext):
            print(f"Error: cannot open file {name}{ext}", file=sys.stderr)
            return 1
    if os.environ.get("FAKE_CUIK_PIDFILE"):
        with open(os.environ["FAKE_CUIK_PIDFILE"], "w") as f:
            f.write(str(os.getpid()))
    want = os.environ.get("FAKE_CUIK_CHECK_SIGMA")
    if want is not None:
        with open(name + ".param") as f:
            m = re.search(r"^SIGMA\s*=\s*(\S+)", f.read(), re.MULTILINE)
        if not m or float(m.group(1)) != float(want):
            print(f"SIGMA is {m.group(1) if m else 'missing'}, expected {want}", file=sys.stderr)
            return 3
    with open(os.environ["FAKE_CUIK_REPLAY"]) as f:
        text = f.read()
    delay = float(os.environ.get("FAKE_CUIK_DELAY", "0"))
    start = text.index("SOLUTIONS")
    start = text.index("\n", start) + 1
    stats = text.index("STATITISTICS")
    boxes = re.findall(r"[^{}]*\{[^}]*\}", text[start:stats])
    with open(name + ".sol", "w") as out:
        out.write(text[:start])
        out.flush()
        if os.environ.get("FAKE_CUIK_EXIT"):
            print("Error: the stand-in was told to fail", file=sys.stderr)
            return int(os.environ["FAKE_CUIK_EXIT"])
        for box in boxes:
            if delay:
                time.sleep(delay)
            out.write(box)
            out.flush()
        out.write(text[start + sum(map(len, boxes)):])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
