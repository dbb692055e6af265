"""The intermediate representation: a system of polynomial equations.

A :class:`System` is what every pass takes and returns and what every target
renders. Equations are SymPy expressions meaning ``expr REL 0``; variables
and user constants are SymPy symbols named as in the source. Constants stay
symbols in the equations (``l1*c1``), with exact values in
:attr:`System.constants`.

Every node has an :class:`Origin`: the span of the statement it came from and
a short description, so a generated equation can say "from the limit on line
12".
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Optional

import sympy

from .errors import Diagnostic, Span


def file_stem(file: str, default: str) -> str:
    """The name a system takes from its file when it has no name of its own."""
    base = os.path.basename(file)
    stem = base.rsplit(".", 1)[0] if "." in base else base
    return stem or default


@dataclass(frozen=True)
class Origin:
    """Where an IR node comes from: a statement of the source, or a pass."""

    kind: str  # "var", "angle", "eq", "limit", "rank", "norm", "aux", "import", "mechanism",
    #            "section"
    description: str
    span: Optional[Span] = None

    def where(self) -> str:
        if self.span is None:
            return self.description
        if self.span.on_command_line:  # a --section flag: its line 1 is no line of the file
            return f"{self.description} ({self.span.file})"
        return f"{self.description} (line {self.span.line})"


@dataclass(frozen=True)
class Constant:
    name: str
    value: sympy.Expr  # exact
    origin: Origin
    source: str = ""  # the defining expression as written

    @property
    def symbol(self) -> sympy.Symbol:
        return sympy.Symbol(self.name)


#: Variable kinds, with the role they play in the procedure.
VARIABLE_KINDS = {
    "var": "variable",
    "cos": "cosine of an angle",
    "sin": "sine of an angle",
    "slack_cos": "slack cosine of a distance limit",
    "slack_sin": "slack sine of a distance limit",
    "limit_cos": "cosine of a limited angle",
    "limit_slack": "slack of an angle limit",
    "multiplier": "multiplier",
    "aux": "auxiliary product",
}


@dataclass(frozen=True)
class Variable:
    name: str
    lo: sympy.Expr
    hi: sympy.Expr
    kind: str  # a key of VARIABLE_KINDS
    origin: Origin
    block: str = "SYSTEM"  # the CUIK variable block: SYSTEM, SECONDARY, DUMMY, CARTESIAN

    @property
    def symbol(self) -> sympy.Symbol:
        return sympy.Symbol(self.name)


@dataclass(frozen=True)
class Angle:
    name: str
    cos: str
    sin: str
    origin: Origin
    # defined: its cosine and sine are defined by equations of Φ (a body's angle
    # through a joint angle, in a mechanism), so it gets no circle of its own
    defined: bool = False


#: Equation kinds, in the order spec section 5 fixes for the output.
EQUATION_KINDS = {
    "kinematic": "kinematic equation",
    "circle": "angle circle",
    "limit_def": "definition of a limited quantity",
    "limit_slack": "joint limit as an equation",
    "limit_face": "joint limit at a bound (a face system of --faces)",
    "rank": "rank condition",
    "norm": "normalization",
    "aux": "auxiliary product",
    "section": "section (cuts the singularity set; not part of Phi)",
    "limit_range": "range of a limit not at a bound (a face system; not part of Phi)",
}

#: The kinds of the equations of Φ; the others (the rank pass's "rank" and "norm", the
#: cuik target's "aux", "section", "limit_range") are not differentiated and get no
#: multiplier.
PHI_KINDS = ("kinematic", "circle", "limit_def", "limit_slack", "limit_face")


@dataclass(frozen=True)
class Equation:
    expr: sympy.Expr  # the equation is ``expr REL 0``
    kind: str  # a key of EQUATION_KINDS
    origin: Origin
    relation: str = "="  # "=", "<=" or ">="
    block: str = "SYSTEM"  # the CUIK equation block: SYSTEM, COORD, DUMMY
    note: str = ""  # e.g. "d/d c1" for a rank condition


@dataclass(frozen=True)
class Limit:
    """A joint limit, as written; the limits pass turns it into equations."""

    label: str
    kind: str  # "distance" or "angle"
    lo: sympy.Expr
    hi: sympy.Expr
    origin: Origin
    cos_name: str  # distance: slack cosine; angle: cosine of the limited angle
    sin_name: str  # distance: slack sine; angle: the slack t
    variable: Optional[str] = None  # distance limits
    angle_terms: tuple[tuple[str, int], ...] = ()  # angle limits: (angle, integer coefficient)
    shift: sympy.Expr = sympy.Integer(0)  # angle limits: the constant part of the expression
    subject: str = ""  # the limited expression as written ("j2", "g2 - g1", "P.x")


@dataclass(frozen=True)
class Rank:
    """What the rank pass decided: the partition and the multipliers."""

    wrt: tuple[str, ...]
    z: tuple[str, ...]
    multipliers: tuple[tuple[str, int], ...]  # (multiplier name, index of its row in Phi)
    rows_without_multiplier: tuple[int, ...]
    n_phi: int  # ne: the number of equations of Phi (limits included)

    @property
    def expected_dimension(self) -> int:
        return len(self.wrt) + len(self.multipliers) - self.n_phi - 1


@dataclass(frozen=True)
class System:
    name: str
    file: str
    constants: tuple[Constant, ...] = ()
    angles: tuple[Angle, ...] = ()
    variables: tuple[Variable, ...] = ()
    equations: tuple[Equation, ...] = ()
    limits: tuple[Limit, ...] = ()
    outputs: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    wrt: Optional[tuple[str, ...]] = None  # None: no singularity conditions
    wrt_span: Optional[Span] = None
    rank: Optional[Rank] = None
    eliminated: tuple[tuple[str, sympy.Expr], ...] = ()  # (variable, what replaced it)
    # section equations (spec mechanisms section 4): kept out of Φ until the rank
    # conditions are written, then appended by the sections pass
    sections: tuple[Equation, ...] = ()
    mechanism: Optional[object] = None  # the mbsl.mechanism.Mechanism this system was derived from
    # --faces (passes/faces.py): a face system's limits at a bound, (tag, text) as
    # ("p1_hi", "p1 = 2") (() for the interior; None for a system that is not a face),
    # and the whole system's face systems
    face: Optional[tuple[tuple[str, str], ...]] = None
    faces: tuple["System", ...] = ()
    warnings: tuple[Diagnostic, ...] = ()
    passes: tuple[str, ...] = field(default=())  # names of the passes applied, in order

    def replace(self, **changes) -> "System":
        return dataclasses.replace(self, **changes)

    # ----------------------------------------------------------- look-ups
    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def face_text(self) -> str:
        """--faces: the limits this face system has at a bound, as text ("p1 = 2, ..."; ""
        for the interior and for a system that is no face)."""
        return ", ".join(text for _, text in self.face or ())

    def variable_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    def constant_values(self) -> dict[sympy.Symbol, sympy.Expr]:
        """Symbol -> exact value, for substituting the constants."""
        return {c.symbol: c.value for c in self.constants}

    def is_constant(self, name: str) -> bool:
        return any(c.name == name for c in self.constants)

    # ------------------------------------------------------------- counts
    @property
    def n_equations(self) -> int:
        return len(self.equations)

    @property
    def n_variables(self) -> int:
        return len(self.variables)

    @property
    def expected_dimension(self) -> int:
        """The dimension the solution set has generically."""
        if self.rank is not None and self.rank.multipliers:
            # each section equation cuts one dimension
            cut = sum(1 for e in self.equations if e.kind == "section")
            return self.rank.expected_dimension - cut
        # no rank conditions (none asked, or every variable is of interest): Phi alone
        n_eq = sum(1 for e in self.equations if e.relation == "=")
        return self.n_variables - n_eq
