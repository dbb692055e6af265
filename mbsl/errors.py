"""Source spans, the one error type of the compiler, and its renderer.

Every diagnostic (error or warning) is drawn the same way::

    three_r.mbs:12:7: error: undeclared name 'g4'
       12 | limit g4 - g2 in [-pi/3, pi/3]
          |       ^~
    three_r.mbs:5:7: note: ...

The CLI catches :class:`MbslError` and nothing else; any other exception is a
bug in the compiler and keeps its traceback.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence

_LINE_END = re.compile(r"\r\n|\r|\n")


def source_lines(text: str) -> list[str]:
    """The lines of a source text as the compiler counts them: \\n, \\r\\n and a lone \\r end
    a line (as in the Language Server Protocol); U+2028, \\x85, \\x0c and the other
    characters str.splitlines() also splits at do not. A final line end starts no line."""
    lines = _LINE_END.split(text)
    if len(lines) > 1 and lines[-1] == "":
        lines.pop()
    return lines


#: The longest word (a name, a number) a message shows whole, and the widest excerpt.
MAX_WORD = 40
MAX_EXCERPT = 400
_LONG_WORD = re.compile(r"[A-Za-z0-9_.+-]{%d,}" % (MAX_WORD + 1))  # a path's '/' ends a word


def elide(message: str) -> str:
    """A message with every word longer than MAX_WORD characters cut to its first ones and
    its length (a 999-digit number, a 10 MB name)."""
    return _LONG_WORD.sub(lambda m: f"{m.group(0)[:16]}... ({len(m.group(0))} characters)",
                          message)


@dataclass(frozen=True)
class Span:
    """A region of a source file; lines and columns are 1-based, end exclusive."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"

    @property
    def on_command_line(self) -> bool:
        """A span in the text of a command-line flag, not of a file: its pseudo-file is the
        flag and its index ('--section 2'), which no file given on the command line is."""
        return self.file.startswith("--")

    def to(self, other: "Span") -> "Span":
        """The span from the start of self to the end of other."""
        return Span(self.file, self.line, self.column, other.end_line, other.end_column)

    @staticmethod
    def point(file: str, line: int, column: int) -> "Span":
        return Span(file, line, column, line, column + 1)


@dataclass(frozen=True)
class Note:
    message: str
    span: Optional[Span] = None


@dataclass(frozen=True)
class Diagnostic:
    severity: str  # "error" or "warning"
    message: str
    span: Optional[Span] = None
    notes: tuple[Note, ...] = field(default=())
    file: Optional[str] = None  # for a diagnostic about a whole file (no span)


class MbslError(Exception):
    """A mistake in the user's input, located in the source when possible."""

    def __init__(
        self,
        message: str,
        span: Optional[Span] = None,
        notes: Sequence[Note] = (),
        file: Optional[str] = None,
    ):
        super().__init__(message)
        self.diagnostic = Diagnostic("error", message, span, tuple(notes), file)

    @property
    def message(self) -> str:
        return self.diagnostic.message

    @property
    def span(self) -> Optional[Span]:
        return self.diagnostic.span


def warning(message: str, span: Optional[Span] = None, notes: Sequence[Note] = ()) -> Diagnostic:
    return Diagnostic("warning", message, span, tuple(notes))


def _excerpt(span: Span, sources: Mapping[str, str]) -> list[str]:
    text = sources.get(span.file)
    if text is None:
        return []
    lines = source_lines(text) or [""]
    if not 1 <= span.line <= len(lines):
        return []
    line = lines[span.line - 1].expandtabs(1)
    start = max(span.column - 1, 0)
    if span.end_line == span.line:
        width = max(span.end_column - span.column, 1)
    else:
        width = max(len(line) - start, 1)
    width = min(width, max(len(line) - start, 1))
    if len(line) > MAX_EXCERPT:  # a window around the culprit, its caret cut to fit
        first = max(0, start - MAX_EXCERPT // 3)
        last = min(len(line), first + MAX_EXCERPT)
        left, right = ("..." if first else ""), ("..." if last < len(line) else "")
        line = left + line[first:last] + right
        start = start - first + len(left)
        width = max(1, min(width, last - (start - len(left))))
    gutter = f"{span.line:>5} | "
    caret = " " * (len(gutter) - 2) + "| " + " " * start + "^" + "~" * (width - 1)
    return [gutter + line, caret]


def _render_one(severity: str, message: str, span: Optional[Span], file: Optional[str],
                sources: Mapping[str, str]) -> list[str]:
    message = elide(message)
    if span is not None:
        out = [f"{span}: {severity}: {message}"]
        out.extend(_excerpt(span, sources))
        return out
    prefix = f"{file}: " if file else ""
    return [f"{prefix}{severity}: {message}"]


def render(diag: Diagnostic, sources: Mapping[str, str]) -> str:
    """The diagnostic as text, with the source line and a caret under the culprit."""
    out = _render_one(diag.severity, diag.message, diag.span, diag.file, sources)
    for note in diag.notes:
        out.extend(_render_one("note", note.message, note.span, None, sources))
    return "\n".join(out) + "\n"
