"""The syntax tree of an MBSL file: what the parser hands to the passes.

Frozen dataclasses, each with the span of the source it came from. Nothing
here knows about Lark; nothing after the front end sees a ``lark.Tree``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

from .errors import Span


@dataclass(frozen=True)
class Ident:
    name: str
    span: Span


# ---------------------------------------------------------------- expressions

@dataclass(frozen=True)
class Num:
    text: str
    span: Span


@dataclass(frozen=True)
class Name:
    name: str
    span: Span


@dataclass(frozen=True)
class Unary:
    op: str  # "-" or "+"
    operand: "Expr"
    span: Span


@dataclass(frozen=True)
class Binary:
    op: str  # "+", "-", "*", "/", "^"
    left: "Expr"
    right: "Expr"
    span: Span


@dataclass(frozen=True)
class Call:
    func: Ident
    args: tuple["Expr", ...]
    span: Span


Expr = Union[Num, Name, Unary, Binary, Call]


# ----------------------------------------------------------------- statements

@dataclass(frozen=True)
class MechanismStmt:
    name: Ident
    span: Span


@dataclass(frozen=True)
class ConstDef:
    name: Ident
    expr: Expr
    span: Span


@dataclass(frozen=True)
class AngleDecl:
    name: Ident
    cos: Optional[Ident]
    sin: Optional[Ident]
    span: Span


@dataclass(frozen=True)
class Range:
    lo: Expr
    hi: Expr
    span: Span


@dataclass(frozen=True)
class VarDecl:
    name: Ident
    range: Range
    span: Span


@dataclass(frozen=True)
class EqStmt:
    lhs: Expr
    rhs: Expr
    span: Span


@dataclass(frozen=True)
class LimitStmt:
    label: Optional[Ident]
    target: Expr
    range: Range
    names: Optional[tuple[Ident, Ident]]
    span: Span


@dataclass(frozen=True)
class RoleStmt:
    role: str  # "output" or "input"
    names: tuple[Ident, ...]
    span: Span


@dataclass(frozen=True)
class SingularStmt:
    names: tuple[Ident, ...]  # empty unless role == "names"
    role: str  # "names", "outputs", "inputs" or "none"
    span: Span


# ----------------------------------------------------------------- mechanisms
# spec/mbsl-mechanisms.md section 1. A quantity (P.x, B.angle, J) is a Name
# or an Ident whose text holds the dot: "P.x".


@dataclass(frozen=True)
class GeometryStmt:
    kind: str  # "planar" or "spatial"
    span: Span


@dataclass(frozen=True)
class BodyDecl:
    name: Ident
    translating: bool
    span: Span


@dataclass(frozen=True)
class Vector:
    components: tuple["Expr", ...]
    span: Span


@dataclass(frozen=True)
class End:
    """An end of a joint or a point's definition: a named point, or BODY(X, Y[, Z])."""

    body: Ident  # the body, or the named point when coords is None
    coords: Optional[Vector]
    span: Span


@dataclass(frozen=True)
class PointDef:
    name: Ident
    end: End
    span: Span


@dataclass(frozen=True)
class JointOption:
    kind: str  # "axis", "along", "axes", "length", "normal", "corners" or "as"
    values: tuple  # Vectors (axis, along, axes, normal, corners), an Expr (length), two
    #                Idents (as)
    span: Span


@dataclass(frozen=True)
class JointStmt:
    kind: str  # "revolute", "prismatic", "spherical", "universal", "leg", "rod", "patch"
    name: Ident
    first: End
    second: End
    options: tuple[JointOption, ...]
    span: Span

    def option(self, kind: str) -> Optional[JointOption]:
        return next((o for o in self.options if o.kind == kind), None)


@dataclass(frozen=True)
class BoundItem:
    quantity: Ident
    range: Range
    span: Span


@dataclass(frozen=True)
class RotFactor:
    axis: Union[Ident, Vector]  # x, y, z or (AX, AY, AZ)
    angle: "Expr"
    span: Span


@dataclass(frozen=True)
class Rotation:
    factors: tuple[RotFactor, ...]  # empty: identity
    span: Span


@dataclass(frozen=True)
class SectionItem:
    lhs: "Expr"
    rhs: Union["Expr", Rotation]
    span: Span


Statement = Union[MechanismStmt, ConstDef, AngleDecl, VarDecl, EqStmt, LimitStmt, RoleStmt,
                  SingularStmt, GeometryStmt, BodyDecl, PointDef, JointStmt, BoundItem,
                  SectionItem]


@dataclass(frozen=True)
class Program:
    file: str
    statements: tuple[Statement, ...]
    text: str = ""  # the source, for descriptions of generated nodes
    # the texts of statements appended from elsewhere (a --section flag), by the pseudo-file
    # name their spans carry: a generated node's description quotes its own text
    sources: tuple[tuple[str, str], ...] = ()

    def source_of(self, span: Span) -> str:
        """The source text of a span, comments left out, runs of white space folded."""
        text = self.text if span.file == self.file else dict(self.sources).get(span.file, "")
        kept = []
        for line in span_text(text, span).split("\n"):
            cut = [i for i in (line.find("#"), line.find("//")) if i >= 0]
            kept.append(line[: min(cut)] if cut else line)
        return " ".join(" ".join(kept).split())


def span_text(text: str, span: Span) -> str:
    """The characters of text that span covers (lines joined by newlines)."""
    lines = text.splitlines()
    if not lines or span.line > len(lines):
        return ""
    if span.line == span.end_line:
        return lines[span.line - 1][span.column - 1: span.end_column - 1]
    return "\n".join([lines[span.line - 1][span.column - 1:]]
                     + lines[span.line: span.end_line - 1]
                     + [lines[span.end_line - 1][: span.end_column - 1]])
