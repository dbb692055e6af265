"""The .sol front end: a CUIK solution file -> :class:`SolutionFile`.

A third front end, for what the CUIK solver writes (``cuik NAME`` reads
NAME.cuik and NAME.param and writes NAME.sol). The layout, as CuikSuite 3
writes it (tests/cuik-solutions/README.md):

- a header: ``Random seed: N``, ``% COMPILATION FLAGS:`` (``%   NAME: VALUE``),
  ``% PARAMETERS:`` (``   NAME = VALUE``, up to a blank line),
  ``Equations from file: NAME.cuik`` followed by the system as CUIK read it,
  its simplified system, ``Cuik executed in N processors``;
- ``SOLUTIONS (to input file NAME.cuik):``, then the boxes, each
  ``K (err:E tm:T):{ N  x[lo,hi] y[lo,hi] ... }``; a box may span lines
  (only the tokens matter), the intervals are named; CUIK marks a box it kept
  after a numerical error with ``E`` before K (``E 1806 (err:...``) and a box
  it proved to hold a solution with ``<S>`` before the ``{``;
- ``STATITISTICS FOR Cuik:`` (CUIK's spelling; ``STATISTICS`` is accepted
  too): volumes, ``User time in process``, ``N processed boxes``, ``N
  solution boxes``, ``N empty boxes``, ``N bisected boxes``, ``N Errors``;
  then the banner ``END OF THE SOLUTION FILE``; where CUIK's simplification
  finds the system has no solution it writes ``INCONSISTENT INPUT CUIK
  SYSTEM`` before the solutions line, and no box and no statistics follow.

The header and the statistics are line-oriented and the echoed system is
free text (any .cuik file, comments included), so there is no grammar for
the whole file: this is a hand-written reader. The header and the
statistics are read line by line with anchored regular expressions; the
boxes, which are token-oriented, by a small scanner with a cursor that knows
what it expects next (a number, a name, a bracket), so every mistake is an
:class:`MbslError` at its line and column: a garbled box, an interval with lo
> hi, a box whose variable count or names differ from the others, a file
that ends early (an interrupted run: ``partial=True`` keeps the complete
boxes), statistics that report another number of solution boxes than the
file holds.

No Lark, no SymPy, no numpy here: reading a .sol is plain text work.
"""

from __future__ import annotations

import bisect
import math
import re
from dataclasses import dataclass, field
from typing import Optional

from ..errors import MbslError, Note, Span

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:inf|nan)"
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_WS = re.compile(r"\s*")
_NUMBER_RE = re.compile(_NUMBER, re.IGNORECASE)
_INT_RE = re.compile(r"\d+")
_NAME_RE = re.compile(_NAME)
# one whole interval, the fast path; anything else goes through the token scanner
_INTERVAL_RE = re.compile(r"\s*(" + _NAME + r")\[\s*(" + _NUMBER + r")\s*,\s*(" + _NUMBER
                          + r")\s*\]", re.IGNORECASE)

_SOLUTIONS_RE = re.compile(r"^\s*SOLUTIONS\b(.*)$")
_STATS_RE = re.compile(r"^\s*STATI?TISTICS FOR\b")
_END_RE = re.compile(r"^\s*END OF THE SOLUTION FILE\s*$")
#: what CUIK writes instead of boxes and statistics when its simplification finds the
#: system has no solution
_INCONSISTENT_RE = re.compile(r"^\s*INCONSISTENT INPUT CUIK SYSTEM\s*$")
_PARAM_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(\S(?:.*\S)?)\s*$")
_FLAG_RE = re.compile(r"^%\s*([A-Za-z][A-Za-z0-9 _-]*?)\s*:\s*(\S.*?)\s*$")

#: statistics: label -> (field, type); the value follows the label and a colon
_STAT_FIELDS = {
    "N processed boxes": ("processed_boxes", int),
    "N solution boxes": ("solution_boxes", int),
    "N empty boxes": ("empty_boxes", int),
    "N bisected boxes": ("bisected_boxes", int),
    "N Errors": ("errors", int),
    "Max depth": ("max_depth", int),
    "User time in process": ("user_time", float),
}


@dataclass(frozen=True)
class Box:
    """One solution box: CUIK's number, the error and time it reports, the intervals."""

    number: int
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    span: Span  # the box's number, where the box starts
    err: Optional[float] = None
    time: Optional[float] = None
    # CUIK's marks: " E" before the number, a box it kept after a numerical error in its
    # reduction (counted in "N Errors"); "<S>" after the header, a box it reduced to one
    # holding a solution
    error: bool = False
    proven: bool = False

    @property
    def line(self) -> int:
        return self.span.line


@dataclass(frozen=True)
class Statistics:
    """The statistics block; a count the file does not give is None."""

    solution_boxes: int
    span: Span  # of the solution-box count
    processed_boxes: Optional[int] = None
    empty_boxes: Optional[int] = None
    bisected_boxes: Optional[int] = None
    errors: Optional[int] = None
    max_depth: Optional[int] = None
    user_time: Optional[float] = None  # seconds


@dataclass(frozen=True)
class SolutionFile:
    file: str
    names: tuple[str, ...]  # the variables, in the order of every box
    boxes: tuple[Box, ...]
    parameters: dict[str, str] = field(default_factory=dict)  # NAME -> the value as written
    flags: dict[str, str] = field(default_factory=dict)  # compilation flags
    seed: Optional[int] = None
    system_file: Optional[str] = None  # "Equations from file: ..."
    system_text: str = ""  # the system as CUIK echoed it
    simplified_text: str = ""  # CUIK's simplified system, as echoed
    statistics: Optional[Statistics] = None  # None for a partial file
    complete: bool = True  # False: the file ends early (read with partial=True)
    # CUIK found the system inconsistent before any box: no solution (and no CPU time)
    inconsistent: bool = False

    @property
    def name(self) -> str:
        base = (self.system_file or self.file).replace("\\", "/").rsplit("/", 1)[-1]
        return base[:-5] if base.lower().endswith(".cuik") else base.rsplit(".", 1)[0] or base

    @property
    def sigma(self) -> Optional[float]:
        """The run's SIGMA (the size of the boxes returned), if the header gives it."""
        text = self.parameters.get("SIGMA")
        return float(text) if text is not None else None

    def arrays(self):
        """(lo, hi), two numpy arrays of shape (boxes, variables)."""
        import numpy as np
        n = len(self.names)
        lo = np.array([b.lo for b in self.boxes], dtype=float).reshape(-1, n)
        hi = np.array([b.hi for b in self.boxes], dtype=float).reshape(-1, n)
        return lo, hi


def decode(file: str, data: bytes) -> str:
    """Bytes -> text: UTF-8, else Latin-1 (the echoed .cuik may have Latin-1 comments)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_file(path: str, partial: bool = False) -> tuple[SolutionFile, str]:
    """Read and parse a .sol file; (the solutions, the text, for diagnostics)."""
    from ..driver import read_bytes
    data = read_bytes(path)
    text = decode(path, data)
    return parse(text, path, partial), text


class _Text:
    """The text with its line starts, for offset -> (line, column)."""

    def __init__(self, text: str, file: str):
        self.text = text
        self.file = file
        self.starts = [0] + [m.end() for m in re.finditer(r"\n", text)]

    def where(self, pos: int) -> tuple[int, int]:
        line = bisect.bisect_right(self.starts, pos)
        return line, pos - self.starts[line - 1] + 1

    def span(self, start: int, end: Optional[int] = None) -> Span:
        line, col = self.where(start)
        end = start + 1 if end is None or end <= start else end
        end_line, end_col = self.where(end)
        if end_line != line:  # keep carets on one line
            end_line, end_col = line, col + max(self.line_end(start) - start, 1)
        return Span(self.file, line, col, end_line, end_col)

    def line_end(self, pos: int) -> int:
        nl = self.text.find("\n", pos)
        return len(self.text) if nl < 0 else nl

    def end_span(self) -> Span:
        """The last character of the file that is not white space (or 1:1)."""
        stripped = self.text.rstrip()
        if not stripped:
            return Span(self.file, 1, 1, 1, 2)
        return self.span(len(stripped) - 1)


def _found(text: str, pos: int) -> tuple[str, int]:
    """What is at pos, for 'expected X, found Y', and its length (for the caret)."""
    if pos >= len(text):
        return "the end of the file", 1
    if text[pos] in "\r\n":
        return "the end of the line", 1
    m = re.match(r"[A-Za-z0-9_.+-]+|\S", text[pos:pos + 40])
    word = m.group(0) if m else text[pos]
    return f"'{word}'", len(word)


def _what(text: str, pos: int) -> str:
    return _found(text, pos)[0]


class _Truncated(Exception):
    """The file ends inside a box (raised to the caller, who decides)."""

    def __init__(self, box_start: int):
        self.box_start = box_start


class _Boxes:
    """The scanner of the solutions region."""

    def __init__(self, src: _Text, start: int, stop: int):
        self.src = src
        self.text = src.text
        self.pos = start
        self.stop = stop  # where the statistics start (or the end of the file)
        self.box_start = start

    def skip(self) -> None:
        self.pos = _WS.match(self.text, self.pos, self.stop).end()

    def at_end(self) -> bool:
        self.skip()
        return self.pos >= self.stop

    def fail(self, expected: str, at: Optional[int] = None):
        if at is None:
            self.skip()
            at = self.pos
            if at >= self.stop:
                raise _Truncated(self.box_start)
        what, length = _found(self.text, at)
        raise MbslError(f"expected {expected}, found {what}", self.src.span(at, at + length))

    def char(self, c: str, expected: Optional[str] = None) -> int:
        self.skip()
        if self.pos < self.stop and self.text[self.pos] == c:
            self.pos += 1
            return self.pos - 1
        self.fail(expected or f"'{c}'")

    def regex(self, rx: re.Pattern, expected: str) -> tuple[str, int]:
        self.skip()
        m = rx.match(self.text, self.pos, self.stop)
        if not m:
            self.fail(expected)
        self.pos = m.end()
        # a number glued to letters (1.5x, 2e) is garbled, not a number and a name
        if rx is not _NAME_RE and self.pos < self.stop and \
                (self.text[self.pos].isalnum() or self.text[self.pos] in "_."):
            self.pos = m.start()
            self.fail(expected, m.start())
        return m.group(0), m.start()

    def number(self, expected: str = "a number") -> tuple[float, int]:
        text, at = self.regex(_NUMBER_RE, expected)
        return float(text), at

    def box(self):
        """K (key:value ...):{ N  name[lo,hi] ... } -> (K, err, tm, start, names, values)."""
        self.skip()
        self.box_start = self.pos
        error = self.mark("E")
        k_text, k_at = self.regex(_INT_RE, "a box ('K (err:E tm:T):{ N  x[lo,hi] ... }') or "
                                           "the statistics")
        attrs: dict[str, float] = {}
        self.skip()
        if self.pos < self.stop and self.text[self.pos] == "(":
            self.pos += 1
            while True:
                self.skip()
                if self.pos < self.stop and self.text[self.pos] == ")":
                    self.pos += 1
                    break
                key, _ = self.regex(_NAME_RE, "a field of the box header (err:E) or ')'")
                self.char(":")
                attrs[key.lower()], _ = self.number(f"a number after '{key}:'")
        self.char(":", "':' after the box header")
        self.skip()
        proven = self.mark("<S>")
        self.char("{", "'{' to open the box")
        n_text, n_at = self.regex(_INT_RE, "the number of variables of the box")
        names: list = []
        values: list = []
        while True:
            self.skip()
            if self.pos < self.stop and self.text[self.pos] == "}":
                self.pos += 1
                break
            m = _INTERVAL_RE.match(self.text, self.pos, self.stop)
            if m and not (m.end() < self.stop and self.text[m.end()].isalnum()):
                names.append((m.group(1), m.start(1)))
                values.append((float(m.group(2)), float(m.group(3)), m.start(2), m.end()))
                self.pos = m.end()
                continue
            # the slow path: one token at a time, for the precise error
            name, at = self.regex(_NAME_RE, "a named interval (x[lo,hi]) or '}' to close the box")
            self.char("[", f"'[' after the variable name '{name}'")
            lo, lo_at = self.number(f"the lower bound of '{name}'")
            self.char(",", f"',' between the bounds of '{name}'")
            hi, _ = self.number(f"the upper bound of '{name}'")
            end = self.char("]", f"']' to close the interval of '{name}'") + 1
            names.append((name, at))
            values.append((lo, hi, lo_at, end))
        return (int(k_text), attrs.get("err"), attrs.get("tm"), k_at,
                (int(n_text), n_at), names, values, (error, proven))

    def mark(self, word: str) -> bool:
        """Step over CUIK's mark ``word`` (a token of its own) where it stands next."""
        end = self.pos + len(word)
        if self.text.startswith(word, self.pos) and end < self.stop and \
                self.text[end] in " \t\r\n":
            self.pos = end
            self.skip()
            return True
        return False


def _find_line(lines, rx: re.Pattern, start: int = 0) -> Optional[int]:
    for i in range(start, len(lines)):
        if rx.match(lines[i][1]):
            return i
    return None


def parse(text: str, file: str = "<input>", partial: bool = False) -> SolutionFile:
    """Parse the text of a .sol file. With partial, a file that ends early (an interrupted
    run) gives its complete boxes (``complete`` False) instead of an error."""
    # CRLF line ends read as LF (lines and columns are the same: the \r ends each line)
    text = text.replace("\r\n", "\n")
    if text.startswith("\ufeff"):
        text = text[1:]
    src = _Text(text, file)
    # (offset, text) of every line, without the newline
    lines = [(s, text[s:src.line_end(s)]) for s in src.starts if s < len(text) or s == 0]
    if not text.strip():
        raise MbslError("the file is empty: not a CUIK solution file", file=file)

    sol_i = _find_line(lines, _SOLUTIONS_RE)
    if sol_i is None:
        if any(re.match(r"^\s*\[(SYSTEM|SECONDARY|DUMMY|CARTESIAN) VARS\]", ln)
               for _, ln in lines) and not any("Random seed" in ln for _, ln in lines[:10]):
            raise MbslError("this is a CUIK input file (a system), not a solution file: run "
                            "'cuik NAME' on it, or 'mbslc solve' on its source", file=file)
        if partial:
            raise MbslError("the file ends before its solutions ('SOLUTIONS (to input file "
                            "...):'): the solver stopped before it wrote a box",
                            src.end_span())
        raise MbslError("the file ends before its solutions ('SOLUTIONS (to input file ...):'): "
                        "truncated, or not a CUIK solution file", src.end_span())

    header = _header(src, lines[:sol_i])
    inconsistent_i = _find_line(lines[:sol_i], _INCONSISTENT_RE)
    if inconsistent_i is not None:
        return _inconsistent(src, lines, sol_i, inconsistent_i, file, header, partial)

    stats_i = _find_line(lines, _STATS_RE, sol_i + 1)
    region_start = lines[sol_i][0] + len(lines[sol_i][1])
    region_stop = lines[stats_i][0] if stats_i is not None else len(text)
    boxes, names, truncated_at = _read_boxes(src, region_start, region_stop)

    statistics = None
    complete = True
    problem: Optional[tuple[str, Span]] = None
    if truncated_at is not None:
        problem = (f"the file ends inside box {len(boxes) + 1}: truncated (an interrupted run?)",
                   src.end_span())
    elif stats_i is None:
        problem = (f"the file ends after box {len(boxes)}, before the statistics ('STATITISTICS "
                   "FOR Cuik:'): truncated (an interrupted run?)", src.end_span())
    else:
        statistics, problem = _statistics(src, lines, stats_i)
    if problem is not None:
        if not partial:
            note = ("'mbslc sol --partial' reads the complete boxes of an interrupted run"
                    if boxes else None)
            raise MbslError(problem[0], problem[1], [Note(note)] if note else [])
        complete = False
    if statistics is not None and complete and statistics.solution_boxes != len(boxes):
        raise MbslError(f"the statistics report {statistics.solution_boxes} solution boxes, but "
                        f"the file holds {len(boxes)}", statistics.span,
                        [Note(f"the last box, number {boxes[-1].number}", boxes[-1].span)]
                        if boxes else [])
    return SolutionFile(file=file, names=names, boxes=tuple(boxes),
                        statistics=statistics if complete else None, complete=complete,
                        **header)


def _inconsistent(src: _Text, lines, sol_i: int, at: int, file: str, header: dict,
                  partial: bool) -> SolutionFile:
    """CUIK's simplification found the system has no solution ('INCONSISTENT INPUT CUIK
    SYSTEM'): no box and no statistics, the solutions line then the end banner."""
    end_i = _find_line(lines, _END_RE, sol_i + 1)
    rest = [ln for _, ln in lines[sol_i + 1:end_i if end_i is not None else len(lines)]
            if ln.strip()]
    if rest:
        start, line = next((off, ln) for off, ln in lines[sol_i + 1:] if ln.strip())
        token = start + len(line) - len(line.lstrip())  # its first non-blank character
        raise MbslError(f"CUIK reported the system inconsistent, yet the file goes on after "
                        f"its solutions line: found {_what(src.text, token)}", src.span(start))
    if end_i is None and not partial:
        raise MbslError("the file ends before 'END OF THE SOLUTION FILE': truncated",
                        src.end_span())
    stats = Statistics(solution_boxes=0, span=src.span(lines[at][0]))
    return SolutionFile(file=file, names=(), boxes=(), statistics=stats, complete=True,
                        inconsistent=True, **header)


def _header(src: _Text, lines) -> dict:
    out: dict = {"parameters": {}, "flags": {}, "seed": None, "system_file": None,
                 "system_text": "", "simplified_text": ""}
    i = 0
    system_from: Optional[int] = None
    system_to: Optional[int] = None
    simplified_to: Optional[int] = None
    while i < len(lines):
        start, line = lines[i]
        stripped = line.strip()
        m = re.match(r"^\s*Random seed:\s*(.*?)\s*$", line)
        if m:
            if not re.fullmatch(r"[-+]?\d+", m.group(1)):
                at = start + line.index(":") + 1
                raise MbslError(f"expected the random seed (an integer), found "
                                f"{_what(src.text, _WS.match(src.text, at).end())}",
                                src.span(_WS.match(src.text, at).end()))
            out["seed"] = int(m.group(1))
        elif re.match(r"^%\s*COMPILATION FLAGS:\s*$", line):
            i += 1
            while i < len(lines) and lines[i][1].strip() not in ("%", ""):
                fm = _FLAG_RE.match(lines[i][1])
                if fm:
                    out["flags"][fm.group(1)] = fm.group(2)
                i += 1
            continue
        elif re.match(r"^%\s*PARAMETERS:\s*$", line):
            i += 1
            while i < len(lines) and lines[i][1].strip() and \
                    not lines[i][1].startswith("====="):
                p_start, p_line = lines[i]
                pm = _PARAM_RE.match(p_line)
                if not pm:
                    col = len(p_line) - len(p_line.lstrip())
                    raise MbslError("expected a parameter, NAME = VALUE", src.span(
                        p_start + col, p_start + len(p_line.rstrip())))
                name, value = pm.group(1), pm.group(2)
                if name in ("SIGMA", "EPSILON", "RHO", "SMALL_SIGMA"):
                    try:
                        ok = math.isfinite(float(value)) and float(value) > 0
                    except ValueError:
                        ok = False
                    if not ok:
                        at = p_start + pm.start(2)
                        raise MbslError(f"{name} must be a positive number, found '{value}'",
                                        src.span(at, at + len(value)))
                out["parameters"][name] = value
                i += 1
            continue
        elif stripped.startswith("Equations from file:"):
            out["system_file"] = stripped[len("Equations from file:"):].strip() or None
            system_from = i + 1
        elif system_from is not None and system_to is None and stripped.startswith("====="):
            system_to = i
        elif system_to is not None and simplified_to is None and \
                (stripped.startswith("=====") or stripped.startswith("Cuik executed")):
            simplified_to = i
        i += 1
    if system_from is not None:
        out["system_text"] = _block(lines[system_from:system_to])
        if system_to is not None:
            out["simplified_text"] = _block(lines[system_to + 1:simplified_to])
    return out


def _block(lines) -> str:
    text = "\n".join(ln for _, ln in lines).strip("\n")
    return text + "\n" if text else ""


def _read_boxes(src: _Text, start: int, stop: int):
    """The boxes of the solutions region; (boxes, names, offset of a truncated box or None)."""
    scan = _Boxes(src, start, stop)
    boxes: list[Box] = []
    names: Optional[tuple[str, ...]] = None
    first_spans: list[Span] = []
    while not scan.at_end():
        try:
            number, err, tm, k_at, (n, n_at), box_names, values, (error, proven) = scan.box()
        except _Truncated as t:
            return boxes, names or (), t.box_start
        if n != len(box_names):
            raise MbslError(f"box {number} says it has {n} variables but lists "
                            f"{len(box_names)}", src.span(n_at, n_at + len(str(n))))
        these = tuple(nm for nm, _ in box_names)
        if names is None:
            seen: dict[str, int] = {}
            for nm, at in box_names:
                if nm in seen:
                    raise MbslError(f"variable '{nm}' appears twice in box {number}",
                                    src.span(at, at + len(nm)),
                                    [Note("first here", src.span(seen[nm], seen[nm] + len(nm)))])
                seen[nm] = at
            names = these
            first_spans = [src.span(at, at + len(nm)) for nm, at in box_names]
        elif these != names:
            k = next((i for i, (a, b) in enumerate(zip(these, names)) if a != b),
                     min(len(these), len(names)))
            if k < min(len(these), len(names)):
                nm, at = box_names[k]
                raise MbslError(f"box {number} has '{nm}' where the first box has "
                                f"'{names[k]}': every box lists the same variables in the "
                                "same order", src.span(at, at + len(nm)),
                                [Note("the first box's variable", first_spans[k])])
            raise MbslError(f"box {number} lists {len(these)} variables, the first box "
                            f"{len(names)}", src.span(n_at, n_at + len(str(n))))
        lo = []
        hi = []
        for (nm, _), (a, b, a_at, end) in zip(box_names, values):
            if not (math.isfinite(a) and math.isfinite(b)):
                raise MbslError(f"the interval of '{nm}' is not finite", src.span(a_at, end))
            if a > b:
                raise MbslError(f"the interval of '{nm}' is empty: its lower bound is above "
                                "its upper bound", src.span(a_at, end))
            lo.append(a)
            hi.append(b)
        boxes.append(Box(number, tuple(lo), tuple(hi), src.span(k_at, k_at + len(str(number))),
                         err, tm, error, proven))
    return boxes, names or (), None


def _statistics(src: _Text, lines, stats_i: int):
    """(Statistics or None, None or (the problem, where) for a file that ends early)."""
    values: dict = {}
    count_span: Optional[Span] = None
    end_seen = False
    for start, line in lines[stats_i + 1:]:
        if _END_RE.match(line):
            end_seen = True
            break
        for label, (key, kind) in _STAT_FIELDS.items():
            m = re.match(r"^\s*" + re.escape(label) + r"\s*:\s*", line)
            if not m:
                continue
            at = start + m.end()
            vm = (_INT_RE if kind is int else _NUMBER_RE).match(src.text, at)
            if not vm or (vm.end() < start + len(line) and src.text[vm.end()] not in " \t("):
                raise MbslError(f"expected {'a count' if kind is int else 'a number'} after "
                                f"'{label}:', found {_what(src.text, at)}", src.span(at))
            values[key] = kind(vm.group(0))
            if key == "solution_boxes":
                count_span = src.span(at, vm.end())
    if count_span is None:
        if not end_seen:
            return None, ("the file ends inside the statistics, before the number of solution "
                          "boxes: truncated (an interrupted run?)", src.end_span())
        start, line = lines[stats_i]
        raise MbslError("the statistics do not give the number of solution boxes ('N solution "
                        "boxes: K')", src.span(start, start + len(line.rstrip())))
    stats = Statistics(span=count_span, **values)
    if not end_seen:
        return stats, ("the file ends before 'END OF THE SOLUTION FILE': truncated",
                       src.end_span())
    return stats, None


def merged(sols, name: str) -> SolutionFile:
    """The boxes of several solution files as one (mbslc solve --faces: one file per face
    system), over the variables that every file with boxes has, in the first one's order;
    the boxes renumbered, the CUIK times summed."""
    import dataclasses
    with_boxes = [s for s in sols if s.boxes]
    names: tuple[str, ...] = ()
    if with_boxes:
        common = set.intersection(*(set(s.names) for s in with_boxes))
        names = tuple(n for n in with_boxes[0].names if n in common)
    boxes = []
    for s in with_boxes:
        cols = [s.names.index(n) for n in names]
        for b in s.boxes:
            boxes.append(dataclasses.replace(b, number=len(boxes) + 1,
                                             lo=tuple(b.lo[c] for c in cols),
                                             hi=tuple(b.hi[c] for c in cols)))
    complete = all(s.complete for s in sols)
    stats = None
    if complete:
        times = [s.statistics.user_time for s in sols if s.statistics.user_time is not None]
        stats = Statistics(solution_boxes=len(boxes), span=sols[0].statistics.span,
                           user_time=sum(times) if times else None)
    first = sols[0]
    return SolutionFile(file=name, names=names, boxes=tuple(boxes),
                        parameters=dict(first.parameters), flags=dict(first.flags),
                        statistics=stats, complete=complete,
                        inconsistent=all(s.inconsistent for s in sols))

