"""The MBSL front end: text -> :class:`mbsl.syntax.Program`.

This module is the only one that imports Lark. One ``Transformer`` turns the
parse tree into the frozen syntax tree; Lark's exceptions become
:class:`MbslError` with a located message in words.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import re
from functools import lru_cache
from typing import Optional, Sequence

from lark import Lark, Token, Tree, v_args
from lark.visitors import Transformer_NonRecursive
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from .. import syntax as S
from ..errors import MbslError, Note, Span
from ..resources import lark_parser

KEYWORDS = frozenset(
    "mechanism const angle var eq limit output input singular wrt in as outputs inputs none "
    # spec/mbsl-mechanisms.md section 1
    "planar spatial body translating point revolute prismatic spherical universal leg rod patch "
    "axis axes along length normal corners bound section identity rot".split()
)

#: The keywords that are names too wherever a name may stand (grammar rule ident): the
#: mechanism statements' words, which the parser tells from names by their position.
SOFT_KEYWORDS = frozenset(
    "planar spatial body translating point revolute prismatic spherical universal leg rod patch "
    "axis axes along length normal corners bound section".split()
)

STATEMENT_KEYWORDS = ("mechanism", "const", "angle", "var", "eq", "limit", "output", "input",
                      "singular", "planar", "spatial", "body", "point", "revolute", "prismatic",
                      "spherical", "universal", "leg", "rod", "patch", "bound", "section")


@lru_cache(maxsize=1)
def _parser() -> Lark:
    # The basic lexer (not the contextual one): with the contextual lexer a
    # misspelt keyword in a state that accepts no name ("varr") would lex as
    # the keyword plus a name ("var" "r") and the error would land elsewhere.
    return lark_parser(parser="lalr", lexer="basic", propagate_positions=True,
                       maybe_placeholders=True)


def _span(file: str, meta_or_token) -> Span:
    m = meta_or_token
    return Span(file, m.line, m.column, m.end_line, m.end_column)


class _ToSyntax(Transformer_NonRecursive):
    """Parse tree -> syntax tree. Each method gets the rule's children."""

    def __init__(self, file: str, text: str):
        super().__init__()
        self.file = file
        self.text = text

    def _s(self, meta) -> Span:
        return _span(self.file, meta)

    # names -----------------------------------------------------------------
    @v_args(meta=True)
    def ident(self, meta, children):
        tok = children[0]
        span = _span(self.file, tok)
        if str(tok) in KEYWORDS and str(tok) not in SOFT_KEYWORDS:  # pragma: no cover
            raise MbslError(f"'{tok}' is a keyword and cannot be used as a name", span)
        return S.Ident(str(tok), span)

    @v_args(meta=True)
    def qname(self, meta, children):
        base, attr = children
        if attr is None:
            return base
        return S.Ident(f"{base.name}.{attr}", self._s(meta))

    def attr(self, children):
        return str(children[0])

    # statements --------------------------------------------------------------
    def start(self, children):
        out = []
        for c in children:
            if isinstance(c, list):
                out.extend(c)
            elif c is not None:
                out.append(c)
        return S.Program(self.file, tuple(out), self.text)

    @v_args(meta=True)
    def mechanism_stmt(self, meta, c):
        return S.MechanismStmt(c[0], self._s(meta))

    @v_args(meta=True)
    def const_item(self, meta, c):
        return S.ConstDef(c[0], c[1], self._s(meta))

    def const_stmt(self, c):
        return list(c)

    @v_args(meta=True)
    def angle_item(self, meta, c):
        return S.AngleDecl(c[0], c[1], c[2], self._s(meta))

    def angle_stmt(self, c):
        return list(c)

    @v_args(meta=True)
    def range(self, meta, c):
        return S.Range(c[0], c[1], self._s(meta))

    @v_args(meta=True)
    def var_item(self, meta, c):
        return S.VarDecl(c[0], c[1], self._s(meta))

    def var_stmt(self, c):
        return list(c)

    @v_args(meta=True)
    def eq_stmt(self, meta, c):
        return S.EqStmt(c[0], c[1], self._s(meta))

    @v_args(meta=True)
    def limit_stmt(self, meta, c):
        label, target, rng, a, b = c
        names = (a, b) if a is not None else None
        return S.LimitStmt(label, target, rng, names, self._s(meta))

    @v_args(meta=True)
    def output_stmt(self, meta, c):
        return S.RoleStmt("output", tuple(c), self._s(meta))

    @v_args(meta=True)
    def input_stmt(self, meta, c):
        return S.RoleStmt("input", tuple(c), self._s(meta))

    @v_args(meta=True)
    def singular_stmt(self, meta, c):
        role, names = c[0]
        return S.SingularStmt(names, role, self._s(meta))

    def wrt_names(self, c):
        return ("names", tuple(c))

    def wrt_outputs(self, c):
        return ("outputs", ())

    def wrt_inputs(self, c):
        return ("inputs", ())

    def wrt_none(self, c):
        return ("none", ())

    # mechanisms --------------------------------------------------------------
    @v_args(meta=True)
    def planar_stmt(self, meta, c):
        return S.GeometryStmt("planar", self._s(meta))

    @v_args(meta=True)
    def spatial_stmt(self, meta, c):
        return S.GeometryStmt("spatial", self._s(meta))

    def translating(self, c):
        return True

    @v_args(meta=True)
    def body_item(self, meta, c):
        return S.BodyDecl(c[0], bool(c[1]), self._s(meta))

    def body_stmt(self, c):
        return list(c)

    @v_args(meta=True)
    def vector(self, meta, c):
        return S.Vector(tuple(c), self._s(meta))

    @v_args(meta=True)
    def end_point(self, meta, c):
        return S.End(c[0], None, self._s(meta))

    @v_args(meta=True)
    def end_coords(self, meta, c):
        body, *coords = c
        # the coordinates' own span: from the first to the last expression
        first, last = coords[0].span, coords[-1].span
        span = Span(self.file, first.line, first.column, last.end_line, last.end_column)
        return S.End(body, S.Vector(tuple(coords), span), self._s(meta))

    @v_args(meta=True)
    def point_item(self, meta, c):
        return S.PointDef(c[0], c[1], self._s(meta))

    def point_stmt(self, c):
        return list(c)

    def joint_kind(self, c):
        return str(c[0])

    def _option(kind):
        @v_args(meta=True)
        def method(self, meta, c):
            return S.JointOption(kind, tuple(c), self._s(meta))
        return method

    axis_option = _option("axis")
    along_option = _option("along")
    axes_option = _option("axes")
    length_option = _option("length")
    normal_option = _option("normal")
    corners_option = _option("corners")
    as_option = _option("as")

    @v_args(meta=True)
    def joint_stmt(self, meta, c):
        kind, name, first, second, *options = c
        return S.JointStmt(kind, name, first, second, tuple(options), self._s(meta))

    @v_args(meta=True)
    def bound_item(self, meta, c):
        return S.BoundItem(c[0], c[1], self._s(meta))

    def bound_stmt(self, c):
        return list(c)

    @v_args(meta=True)
    def section_item(self, meta, c):
        return S.SectionItem(c[0], c[1], self._s(meta))

    section_orientation = section_item

    def section_stmt(self, c):
        return list(c)

    def section_items(self, c):  # a --section flag's text: the items, no statement
        return list(c)

    @v_args(meta=True)
    def rot_identity(self, meta, c):
        return S.Rotation((), self._s(meta))

    @v_args(meta=True)
    def rot_product(self, meta, c):
        return S.Rotation(tuple(c), self._s(meta))

    @v_args(meta=True)
    def rot_factor(self, meta, c):
        return S.RotFactor(c[0], c[1], self._s(meta))

    def rot_axis_name(self, c):
        return c[0]

    # expressions -------------------------------------------------------------
    @v_args(meta=True)
    def number(self, meta, c):
        text = str(c[0])
        span = _span(self.file, c[0])
        check_number(text, span)
        return S.Num(text, span)

    def name(self, c):
        ident = c[0]
        return S.Name(ident.name, ident.span)

    @v_args(meta=True)
    def call(self, meta, c):
        func, *args = c
        args = tuple(a for a in args if a is not None)
        return S.Call(func, args, self._s(meta))

    def _binary(op):
        @v_args(meta=True)
        def method(self, meta, c):
            return S.Binary(op, c[0], c[1], self._s(meta))
        return method

    add = _binary("+")
    sub = _binary("-")
    mul = _binary("*")
    div = _binary("/")
    pow = _binary("^")

    def _unary(op):
        @v_args(meta=True)
        def method(self, meta, c):
            return S.Unary(op, c[0], self._s(meta))
        return method

    neg = _unary("-")
    pos = _unary("+")


# ------------------------------------------------------------ syntax errors

_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "$END": "end of file",
}
_OPERATORS = {"+", "-", "*", "/", "^", "**"}


def _describe_terminal(name: str) -> str:
    if name in _WORDS:
        return _WORDS[name]
    term = _parser().get_terminal(name)
    pattern = term.pattern
    if pattern.type == "str":
        return f"'{pattern.value}'"
    if name == "_POW":
        return "'^'"
    return name.lower()


def _expected_in_words(expected) -> str:
    words = sorted({_describe_terminal(t) for t in expected})
    stmt = {f"'{k}'" for k in STATEMENT_KEYWORDS}
    ops = {f"'{o}'" for o in _OPERATORS}
    parts = []
    rest = set(words)
    if stmt <= rest:
        parts.append("a statement (" + ", ".join(STATEMENT_KEYWORDS) + ")")
        rest -= stmt
    if "a name" in rest:  # a mechanism keyword is accepted there as a name: one of its kind
        rest -= {f"'{k}'" for k in SOFT_KEYWORDS}
    expression_start = {"a name", "a number", "'('", "'+'", "'-'"}
    if expression_start <= rest and not (ops - {"'+'", "'-'"}) & rest:
        parts.append("an expression")
        rest -= expression_start
    if len(ops & rest) >= 3:
        parts.append("an operator")
        rest -= ops
    order = {"a name": 0, "a number": 1}
    parts.extend(sorted(rest, key=lambda w: (order.get(w, 2), w)))
    if len(parts) == 1:
        return parts[0]
    return ", ".join(parts[:-1]) + " or " + parts[-1]


def _token_text(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    return f"'{tok}'"


_CLOSERS = {"(": ")", "[": "]"}
_CLOSER_TERMINALS = {")": "RPAR", "]": "RSQB"}


def _tokens_before(text: str, pos: int) -> list[Token]:
    """The tokens of text[:pos] (the prefix lexed without error, since the parser got past it)."""
    try:
        return list(_parser().lex(text[:pos]))
    except UnexpectedInput:  # pragma: no cover - the parser already lexed this prefix
        return []


def _unclosed(tokens: Sequence[Token]) -> Optional[Token]:
    """The innermost '(' or '[' that is still open after tokens."""
    stack: list[Token] = []
    for t in tokens:
        if str(t) in _CLOSERS and t.type in ("LPAR", "LSQB"):
            stack.append(t)
        elif t.type in ("RPAR", "RSQB") and stack:
            stack.pop()
    return stack[-1] if stack else None


def _after(file: str, tok: Token) -> Span:
    """The point just after a token: where a missing token would go."""
    return Span.point(file, tok.end_line, tok.end_column)


def _starts_line(text: str, tok: Token) -> bool:
    before = text[: tok.start_pos]
    line = before[before.rfind("\n") + 1:]
    return line.strip() in ("", ";") or line.rstrip().endswith(";")


def _accepted(err: UnexpectedInput) -> set[str]:
    """The terminals the parser really accepts here (LALR's expected set is too wide)."""
    expected = set(getattr(err, "expected", None) or ())
    ip = getattr(err, "interactive_parser", None)
    if ip is not None:
        try:
            accepts = set(ip.accepts())
        except Exception:  # pragma: no cover - fall back on Lark's own set
            accepts = set()
        if accepts:
            return accepts
    return expected


#: Words users of URDF, CuikSuite's .world files or other tools begin a statement with.
_STATEMENT_ALIASES = {
    "joint": "a joint statement begins with its kind: revolute, prismatic, leg or rod "
             "(spherical, universal in a spatial mechanism), as 'revolute j1: ground(0, 0) -- "
             "link1(0, 0)'",
    "link": "a rigid body is declared with 'body', as 'body link1, link2'",
    "hinge": "a hinge is a 'revolute' joint",
    "pin": "a pin joint is a 'revolute' joint",
    "slider": "a sliding joint is a 'prismatic' joint",
    "fixed": "the fixed body is 'ground' (predefined): join a body to it with a joint",
}
_STATEMENT_ALIASES.update({"joints": _STATEMENT_ALIASES["joint"],
                           "links": _STATEMENT_ALIASES["link"],
                           "bodies": _STATEMENT_ALIASES["link"].replace("rigid body", "body")})
_JOINT_KINDS = ("revolute", "prismatic", "spherical", "universal", "leg", "rod", "patch")
_LISTS = {"body": "bodies", "output": "names", "input": "names", "point": "points",
          "const": "constants", "var": "variables", "angle": "angles", "bound": "bounds"}


def _statement_word(text: str, before: Sequence[Token]) -> Optional[str]:
    """The keyword the statement being parsed begins with."""
    for t in reversed(before):
        if str(t) in STATEMENT_KEYWORDS and _starts_line(text, t):
            return str(t)
    return None


def _mechanism_hint(file: str, text: str, tok: Token, last: Optional[Token], expected: set,
                    before: Sequence[Token], statement_expected: bool) -> Optional[MbslError]:
    """The slips of a hand-written mechanism, in words that say what to write instead."""
    word = str(tok)
    span = _span(file, tok)
    if last is not None and str(last) == "-" and expected == {"MINUS"}:
        return MbslError("a joint's two ends are joined by '--' (two dashes), as "
                         "'revolute j1: ground(0, 0) -- link1(0, 0)'", _span(file, last))
    if expected == {"COLON"} and last is not None and last.type == "NAME" \
            and _statement_word(text, before) in _JOINT_KINDS:
        return MbslError(f"a joint's name is followed by ':', as '{_statement_word(text, before)} "
                         f"{last}: ground(0, 0) -- link1(0, 0)'", _after(file, last))
    if last is not None and str(last) in ("along", "axis", "axes", "as") \
            and word != "(" and "LPAR" in expected:
        example = {"along": "along (1, 0)", "axis": "axis (0, 0, 1)",
                   "axes": "axes (1, 0, 0), (0, 1, 0)", "as": "as (c1, s1)"}[str(last)]
        return MbslError(f"'{last}' takes its components in parentheses, as '{example}'", span)
    if word == "[" and last is not None and last.type == "NAME" and "LPAR" in expected \
            and _statement_word(text, before) in _JOINT_KINDS + ("point",):
        return MbslError(f"a point on a body is written with parentheses, as "
                         f"{last}(x, y)", span)
    if word == "[" and last is not None and str(last) == "limit":
        return MbslError("a limit names what it restricts: write 'limit NAME in [LO, HI]' "
                         "(a statement of its own)", span)
    if word == "deg" and last is not None and last.type == "NUMBER":
        return MbslError(f"unexpected 'deg' right after the number {last}; is a '*' missing? "
                         f"Write {last}*deg", span)
    if tok.type == "NAME" and statement_expected:
        at_start = last is None or _starts_line(text, tok)
        if at_start and word in _STATEMENT_ALIASES:
            return MbslError(f"unknown statement '{word}'; {_STATEMENT_ALIASES[word]}", span)
        stmt = _statement_word(text, before)
        if not at_start and stmt in _LISTS and last is not None and last.type == "NAME":
            second = word if word != str(last) else f"{word}2"  # never 'body b, b'
            return MbslError(f"unexpected name '{word}'; separate the {_LISTS[stmt]} of a "
                             f"'{stmt}' statement with commas, as '{stmt} {last}, {second}'",
                             span)
    return None


def _syntax_error(file: str, text: str, err: UnexpectedInput) -> MbslError:
    if isinstance(err, UnexpectedCharacters):
        ch = text[err.pos_in_stream] if err.pos_in_stream < len(text) else "?"
        span = Span.point(file, err.line, err.column)
        if ch == "{" or ch == "}":
            hint = "; ranges are written [lo, hi]"
        elif ch == "\"" or ch == "'":
            hint = "; MBSL has no strings"
        elif ch == "\u00a0":
            hint = " (a non-breaking space); use a plain space"
        elif ch == ">" and err.pos_in_stream > 0 and text[err.pos_in_stream - 1] == "-":
            return MbslError("'->' between a joint's two ends: they are joined by '--' (two "
                             "dashes), as 'revolute j1: ground(0, 0) -- link1(0, 0)'",
                             Span(file, err.line, err.column - 1, err.line, err.column + 1))
        else:
            hint = ""
        if not ch.isprintable() or ch.isspace():
            shown = f"U+{ord(ch):04X}"
        else:
            shown = f"'{ch}'"
        return MbslError(f"unexpected character {shown}{hint}", span)
    expected = _accepted(err)
    eof = isinstance(err, UnexpectedEOF) or (isinstance(err, UnexpectedToken)
                                             and err.token.type == "$END")
    pos = len(text) if eof else err.token.start_pos
    before = _tokens_before(text, pos)
    last = before[-1] if before else None
    tok = None if eof else err.token
    # a missing closing bracket: say so, and point where it should be
    opener = _unclosed(before)
    if opener is not None and last is not None:
        closer = _CLOSERS[str(opener)]
        if _CLOSER_TERMINALS[closer] in expected and (
                eof or str(tok) in STATEMENT_KEYWORDS or tok.line > last.end_line
                or tok.type in ("RPAR", "RSQB")):
            return MbslError(f"missing '{closer}' to close the '{opener}' at line {opener.line}, "
                             f"column {opener.column}", _after(file, last),
                             [Note(f"the '{opener}' is here", _span(file, opener))])
    if not eof and tok.type in ("RPAR", "RSQB") and opener is None:
        pair = "(" if str(tok) == ")" else "["
        return MbslError(f"unmatched '{tok}': no '{pair}' is open before it", _span(file, tok))
    if eof:
        if last is None:  # pragma: no cover - an empty file parses
            span = Span.point(file, 1, 1)
        else:
            span = _after(file, last)
        where = f" after {_token_text(last)}" if last is not None else ""
        return MbslError(f"unexpected end of file{where}; expected "
                         f"{_expected_in_words(expected)}", span)
    assert isinstance(err, UnexpectedToken)
    span = _span(file, tok)
    statement_expected = {k.upper() for k in STATEMENT_KEYWORDS} <= expected
    hint = _mechanism_hint(file, text, tok, last, expected, before, statement_expected)
    if hint is not None:
        return hint
    word = str(tok)
    at_start = last is None or _starts_line(text, tok)
    if word in STATEMENT_KEYWORDS and not statement_expected:
        if "NAME" in expected and not at_start:
            return MbslError(f"'{word}' is a keyword and cannot be used as a name", span)
        return MbslError(
            f"unexpected {_token_text(tok)}; the statement before it is incomplete: expected "
            f"{_expected_in_words(expected)}", span)
    if word in KEYWORDS and word not in STATEMENT_KEYWORDS:
        if statement_expected and at_start:
            if word == "wrt":
                hint = "; write 'singular wrt ...'"
            else:
                close = difflib.get_close_matches(word, STATEMENT_KEYWORDS, n=1)
                hint = (f"; did you mean '{close[0]}'?" if close else
                        "; a statement begins with " + ", ".join(STATEMENT_KEYWORDS))
            return MbslError(f"'{word}' cannot begin a statement{hint}", span)
        if word in ("in", "as", "wrt") and "NUMBER" in expected:
            return MbslError(f"unexpected '{word}': an expression is missing before it", span)
        if "NAME" in expected:
            return MbslError(f"'{word}' is a keyword and cannot be used as a name", span)
    if str(tok) == "=" and last is not None and str(last) == "=":
        return MbslError("unexpected '='; an equation is written with a single '='", span)
    if tok.type == "NAME" and statement_expected:
        if last is None or _starts_line(text, tok):
            close = difflib.get_close_matches(str(tok), STATEMENT_KEYWORDS, n=1)
            if close:
                return MbslError(f"unknown statement '{tok}'; did you mean '{close[0]}'?", span)
            return MbslError(f"unknown statement '{tok}'; a statement begins with "
                             + ", ".join(STATEMENT_KEYWORDS), span)
        return MbslError(f"unexpected name '{tok}' after a complete statement; is an operator "
                         "missing?", span)
    if statement_expected and str(tok) not in KEYWORDS and (last is None or _starts_line(text, tok)):
        return MbslError(f"unexpected {_token_text(tok)} at the start of a statement; a statement "
                         "begins with " + ", ".join(STATEMENT_KEYWORDS), span)
    return MbslError(f"unexpected {_token_text(tok)}; expected {_expected_in_words(expected)}",
                     span)


def decode(file: str, data: bytes) -> str:
    """Bytes -> text; a file that is not UTF-8 is an error at the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        # the column in characters: the line up to the bad byte is valid UTF-8
        col = len(before[before.rfind(b"\n") + 1:].decode("utf-8")) + 1
        raise MbslError(f"the file is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                        f"{exc.start})", Span.point(file, line, col)) from None


#: The deepest nesting accepted (parentheses, unary signs, powers, products).
#: The transformer is not recursive, and the passes walk a sum's terms in a
#: loop, so a long sum does not count; the rest is walked recursively, and
#: about 500 levels would exhaust Python's default recursion limit.
MAX_DEPTH = 200
_SUMS = ("add", "sub")


#: Digits of a numeral (its mantissa): SymPy reads a longer one wrongly or not at all.
MAX_DIGITS = 1000


def check_number(text: str, span: Span) -> None:
    """The rule for every numeral of both front ends, applied to its text before any
    conversion: at most MAX_DIGITS digits, a value 0 or between 1e-300 and 1e300.

    float() reads the text in one pass and saturates to inf or 0 whatever the exponent
    (1e30853482 costs what 1e400 costs); an exact conversion would build the number
    digit by digit."""
    mantissa = text.lower().partition("e")[0]
    if len(mantissa) > MAX_DIGITS:
        raise MbslError(f"the number {mantissa[:12]}... has {len(mantissa)} digits: numbers "
                        f"have at most {MAX_DIGITS}", span)
    value = float(text)
    nonzero = mantissa.strip("0.") != ""
    if value > 1e300 or (nonzero and value < 1e-300):
        raise MbslError(f"the number {text} is out of range: numbers must lie between "
                        "1e-300 and 1e300", span)


def check_depth(file: str, tree: Tree) -> None:
    """Reject a statement nested too deeply, before anything recurses over it (both front
    ends: each child of the root is a statement or an entry)."""
    for stmt in tree.children:
        if not isinstance(stmt, Tree):
            continue
        stack = [(stmt, 1)]
        while stack:
            node, depth = stack.pop()
            if depth > MAX_DEPTH:
                raise MbslError(f"this statement is nested too deeply: more than {MAX_DEPTH} "
                                "levels of parentheses, signs, products or powers; split it",
                                _span(file, stmt.meta))
            for i, c in enumerate(node.children):
                if isinstance(c, Tree):
                    # the left operand of a sum continues the same sum: a+b+c is flat
                    spine = i == 0 and node.data in _SUMS and c.data in _SUMS
                    stack.append((c, depth if spine else depth + 1))


#: The largest MBSL source read (a regular file is refused before it is read), and the most
#: tokens parsed: a 5,000-joint chain takes about 90,000 tokens and half a minute; a
#: 100,000-term sum would take gigabytes.
MAX_SOURCE_BYTES = 2 ** 20
MAX_TOKENS = 100_000

_LONE_CR = re.compile(r"\r(?!\n)")


def normalize_line_ends(text: str) -> str:
    """A lone \\r made \\n (the same length, so offsets stay): the lexer and the parser's
    line counts know \\n only, and a comment ends at a line end."""
    return _LONE_CR.sub("\n", text) if "\r" in text else text


def check_file_size(path: str, limit: int = MAX_SOURCE_BYTES, what: str = "MBSL",
                    why: str = "") -> None:
    """Refuse a file over limit bytes before reading it (in bounded time and memory): the
    one size check of every front end (what: its format's name; why: a reason to add)."""
    try:
        size = os.stat(path).st_size
    except OSError:
        return  # reading it reports the problem
    if size > limit:
        raise MbslError(f"the file is {size / 2 ** 20:.1f} MiB ({size} bytes); {what} files over "
                        f"{limit // 2 ** 20} MiB are refused{why}", file=path)


def check_size(text: str, file: str) -> None:
    """Refuse a text over MAX_SOURCE_BYTES characters or MAX_TOKENS tokens, counted lazily
    (the tokens are not kept), before the parser builds anything."""
    if len(text) > MAX_SOURCE_BYTES:
        raise MbslError(f"the text has {len(text)} characters; MBSL sources over "
                        f"{MAX_SOURCE_BYTES} are refused", file=file)
    if len(text) < MAX_TOKENS:  # fewer characters than the limit: fewer tokens too
        return
    count = 0
    try:
        for tok in _parser().lex(text):
            count += 1
            if count > MAX_TOKENS:
                raise MbslError(f"the file has more than {MAX_TOKENS} tokens (names, numbers, "
                                "operators): too large to compile; split the system",
                                _span(file, tok))
    except UnexpectedInput:
        return  # the parser reports it, located


def parse(text: str, file: str = "<input>") -> S.Program:
    """Parse MBSL source text into a syntax tree; raises MbslError on bad input."""
    if text.startswith("\ufeff"):
        text = text[1:]
    text = normalize_line_ends(text)
    check_size(text, file)
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as err:
        raise _syntax_error(file, text, err) from None
    check_depth(file, tree)
    try:
        program = _ToSyntax(file, text).transform(tree)
    except VisitError as err:
        if isinstance(err.orig_exc, MbslError):
            raise err.orig_exc from None
        raise
    if not program.statements:
        raise MbslError("the file has no statements; a mechanism needs at least one 'eq'",
                        Span.point(file, 1, 1))
    return program


# ------------------------------------------------------ sections from the command line

#: The option whose text parse_section reads; the pseudo-file of its K-th use is
#: "--section K", so that its errors read "--section 2:1:5: error: ..." over the flag's text.
SECTION_FLAG = "--section"


def section_file(index: int) -> str:
    """The pseudo-file name of the index-th (1-based) --section text, for its spans."""
    return f"{SECTION_FLAG} {index}"


@lru_cache(maxsize=1)
def _section_parser() -> Lark:
    # both start rules: the lexer then knows every keyword, exactly as the file's parser
    # does, and a keyword in the flag is the same error as in a file
    return lark_parser(parser="lalr", lexer="basic", propagate_positions=True,
                       maybe_placeholders=True, start=["start", "section_items"])


def _section_syntax_error(file: str, text: str, err: UnexpectedInput) -> MbslError:
    """A syntax error in a --section text: the slips particular to a flag, then the file's
    own wording, "end of file" read as the end of the flag's text."""
    if not isinstance(err, UnexpectedCharacters):
        eof = isinstance(err, UnexpectedEOF) or err.token.type == "$END"
        pos = len(text) if eof else err.token.start_pos
        before = _tokens_before(text, pos)
        tok = None if eof else err.token
        first = before[0] if before else tok
        if first is not None and str(first) == "section" and first.type != "NAME":
            # 'section' is a name too (a mechanism keyword): the flag's text began with it
            return MbslError(f"{SECTION_FLAG} takes what follows the keyword: write "
                             f"{SECTION_FLAG} 'P.z = 0.5' for 'section P.z = 0.5'",
                             _span(file, first))
        if tok is not None and not before and str(tok) == "section":
            return MbslError(f"{SECTION_FLAG} takes what follows the keyword: write "
                             f"{SECTION_FLAG} 'P.z = 0.5' for 'section P.z = 0.5'",
                             _span(file, tok))
        if tok is not None and not before and str(tok) in STATEMENT_KEYWORDS:
            return MbslError(f"'{tok}' is a keyword: {SECTION_FLAG} takes the equations of a "
                             "section, EXPR = EXPR, not a statement", _span(file, tok))
        if before and "EQUAL" in _accepted(err) and (eof or tok.type == "COMMA"):
            return MbslError("'=' is missing: a section is an equation, EXPR = EXPR, as "
                             "'P.z = 0.5'", _after(file, before[-1]))
    found = _syntax_error(file, text, err)
    message = found.message.replace("end of file", f"end of the {SECTION_FLAG} text")
    return MbslError(message, found.span, found.diagnostic.notes)


def parse_section(text: str, file: str) -> tuple[S.SectionItem, ...]:
    """The items of one section statement, from its text without the keyword (the text of
    a --section flag: 'P.z = 0.5', 'B.orientation = rot(x, 40*deg), B.z = 1'). Spans are in
    ``file``, the flag's pseudo-file, so errors point into the flag's own text."""
    if not text.strip():
        raise MbslError(f"the {SECTION_FLAG} text is empty: write an equation, as 'P.z = 0.5'",
                        Span.point(file, 1, 1))
    try:
        tree = _section_parser().parse(text, start="section_items")
    except UnexpectedInput as err:
        raise _section_syntax_error(file, text, err) from None
    check_depth(file, tree)
    try:
        items = _ToSyntax(file, text).transform(tree)
    except VisitError as err:
        if isinstance(err.orig_exc, MbslError):
            raise err.orig_exc from None
        raise
    return tuple(items)


def parse_sections(texts: Sequence[str]) -> tuple[tuple[S.SectionItem, ...],
                                                   tuple[tuple[str, str], ...]]:
    """The items of the --section texts, each text its own pseudo-file ("--section K"),
    and the (pseudo-file, text) pairs their spans refer to."""
    items: list[S.SectionItem] = []
    sources = []
    for index, text in enumerate(texts, 1):
        file = section_file(index)
        items.extend(parse_section(text, file))
        sources.append((file, text))
    return tuple(items), tuple(sources)


def append_sections(program: S.Program, texts: Sequence[str]) -> S.Program:
    """The program with a section statement appended for each text (--section flags): the
    same as writing 'section TEXT' at the end of the file."""
    if not texts:
        return program
    items, sources = parse_sections(texts)
    return dataclasses.replace(program, statements=program.statements + items,
                               sources=program.sources + sources)
