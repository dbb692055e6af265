"""``mbslc fmt``: the canonical layout of an MBSL file.

The formatter works from the compiler's own parse: the file is first parsed by the front end
(so a mistake gets the usual located error), then by the same grammar with every token kept
(``keep_all_tokens``): the layout is decided per grammar rule, token by token, so the
formatter writes back exactly the tokens of the source, in their order, and only the white
space between them changes (plus ``**`` written ``^`` and ``;`` dropped between statements).
Comments are taken from the lexer (the grammar ignores them) with their positions and put
back where they were: on their own line before the same token, or trailing the same token.

The layout:

- one statement per line, beginning with its keyword in column 1; ``;`` separators dropped;
- a blank line between two statements (or comments) wherever the source has one or more;
- one space around ``=``, binary ``+`` and ``-``, ``--`` and after ``,`` and ``:``; none
  around ``*``, ``/`` and ``^``, inside brackets, after a unary sign, before a call's or a
  body's ``(``, around the ``.`` of a quantity: ``var x in [-l, l]``,
  ``revolute j1: ground(0, 0) -- crank(0, 0)``, ``eq x = l1*cos(g1) + l2*cos(g2)``;
- a trailing comment keeps its column when its line begins where the source line did and
  the code ends at least two spaces before it, else it follows two spaces after the code; a comment inside a statement breaks the
  statement there, and the rest continues on the next line indented by four spaces.

:data:`LAYOUT` holds one entry for every rule of the grammar (the tests check it, and the
formatter refuses a tree it has no entry for), so a statement the language gains must be
given its layout here.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from functools import lru_cache
from typing import Optional

from lark import Lark, Token, Tree

from ..errors import MbslError
from ..frontend.mbs import normalize_line_ends, parse
from ..resources import lark_parser

INDENT = "    "
_TIGHT = (False, False)
_TIGHT_BEFORE = (False, True)
_TIGHT_AFTER = (True, False)
_CALL = {"(": _TIGHT}  # a call or a body's coordinates: f(x), crank(0, 0)
_FACTOR = {"*": _TIGHT, "/": _TIGHT, "^": _TIGHT, "**": _TIGHT}
_SIGN = {"-": _TIGHT_AFTER, "+": _TIGHT_AFTER}

#: Spacing of a token by its text: (a space allowed before it, a space allowed after it).
#: A space goes between two tokens when both allow it; a token the tables do not name
#: allows both (keywords, names, numbers, '=', binary '+' and '-').
PUNCTUATION = {
    ",": _TIGHT_BEFORE, ":": _TIGHT_BEFORE, ")": _TIGHT_BEFORE, "]": _TIGHT_BEFORE,
    "(": _TIGHT_AFTER, "[": _TIGHT_AFTER, ".": _TIGHT,
}

#: One entry for every rule (and alias) of grammar/mbsl.lark: the spacing of that rule's own
#: tokens where it differs from PUNCTUATION.
LAYOUT: dict[str, dict[str, tuple[bool, bool]]] = {
    # statements
    "start": {}, "mechanism_stmt": {}, "const_stmt": {}, "const_item": {}, "angle_stmt": {},
    "angle_item": {}, "var_stmt": {}, "var_item": {}, "eq_stmt": {}, "limit_stmt": {},
    "output_stmt": {}, "input_stmt": {}, "singular_stmt": {}, "wrt_target": {},
    "wrt_names": {}, "wrt_outputs": {}, "wrt_inputs": {}, "wrt_none": {}, "range": {},
    # mechanisms
    "geometry_stmt": {}, "planar_stmt": {}, "spatial_stmt": {}, "body_stmt": {},
    "body_item": {}, "translating": {}, "point_stmt": {}, "point_item": {}, "end": {},
    "end_point": {}, "end_coords": _CALL, "joint_stmt": {}, "joint_kind": {},
    "joint_option": {}, "axis_option": {}, "along_option": {}, "axes_option": {},
    "length_option": {}, "normal_option": {}, "corners_option": {}, "as_option": {},
    "vector": {}, "bound_stmt": {}, "bound_item": {},
    "section_stmt": {}, "section_item": {}, "section_orientation": {}, "rotation": {},
    "rot_identity": {}, "rot_product": {}, "rot_factor": _CALL, "rot_axis": {},
    "rot_axis_name": {},
    # names
    "ident": {}, "qname": {}, "attr": {},
    # expressions
    "expr": {}, "sum": {}, "add": {}, "sub": {}, "product": {}, "mul": _FACTOR,
    "div": _FACTOR, "unary": {}, "neg": _SIGN, "pos": _SIGN, "power": {}, "pow": _FACTOR,
    "atom": {}, "number": {}, "name": {}, "call": _CALL,
}


@lru_cache(maxsize=1)
def _full_parser() -> Lark:
    """The front end's grammar, every token kept (brackets, commas, '**' or '^')."""
    return lark_parser(parser="lalr", lexer="basic", propagate_positions=True,
                       maybe_placeholders=True, keep_all_tokens=True)


def grammar_rule_names() -> set[str]:
    """The names a tree of the grammar can carry: every rule and alias, helpers left out."""
    names = set()
    for rule in _full_parser().rules:
        for name in (rule.origin.name, rule.alias):
            if name and not str(name).startswith("_"):
                names.add(str(name))
    return names


class _Tok:
    __slots__ = ("text", "before", "after", "line", "end_line", "column", "start_pos")

    def __init__(self, text: str, spacing: tuple[bool, bool], tok: Token):
        self.text = text
        self.before, self.after = spacing
        self.line, self.end_line = tok.line, tok.end_line
        self.column = tok.column
        self.start_pos = tok.start_pos


def _statement_tokens(stmt: Tree) -> list[_Tok]:
    """The tokens of one statement, in order, each with its spacing (no recursion: a
    3000-term sum is a 3000-deep tree)."""
    out: list[_Tok] = []
    stack: list[tuple[object, str]] = [(stmt, "start")]
    while stack:
        node, parent = stack.pop()
        if node is None:  # an absent optional part
            continue
        if isinstance(node, Tree):
            rule = str(node.data)
            if rule not in LAYOUT:
                raise AssertionError(f"the formatter has no layout for the grammar rule "
                                     f"'{rule}'; add it to mbsl/editor/fmt.py LAYOUT")
            stack.extend((c, rule) for c in reversed(node.children))
            continue
        text = str(node)
        if text == "**":
            text = "^"
        spacing = LAYOUT[parent].get(text) or PUNCTUATION.get(text) or (True, True)
        if parent == "joint_stmt" and text == "-" and out and out[-1].text == "-":
            out[-1].text = "--"  # the two '-' of a joint's '--' are one token of the layout
            out[-1].before, out[-1].after = True, True
            out[-1].end_line = node.end_line
            continue
        out.append(_Tok(text, spacing, node))
    return out


def _comments(text: str) -> list[Token]:
    return [t for t in _full_parser().lex(text, dont_ignore=True) if t.type == "COMMENT"]


def format_text(text: str, file: str = "<input>") -> str:
    """The canonical layout of an MBSL source; raises MbslError (the front end's) when the
    file does not parse. The result parses to the same syntax tree."""
    program = parse(text, file)  # the located errors, keywords used as names, depth limits
    if text.startswith("\ufeff"):  # one byte-order mark (parse refuses a second)
        text = text[1:]
    text = normalize_line_ends(text)
    tree = _full_parser().parse(text)
    statements = [_statement_tokens(c) for c in tree.children if isinstance(c, Tree)]
    # the events in source order: (position, kind, payload)
    events: list[tuple[int, int, object]] = []
    for i, toks in enumerate(statements):
        for j, t in enumerate(toks):
            events.append((t.start_pos, 1, (i, j, t)))
    for c in _comments(text):
        events.append((c.start_pos, 0, c))
    events.sort(key=lambda e: (e[0], e[1]))

    lines: list[str] = []
    buf = ""           # the output line being built
    prev: Optional[_Tok] = None  # the last token written
    last_line = 0      # the source line where the last token or comment ended
    aligned = False    # the output line begins where its source line did: keep the columns
    for k, (_pos, kind, payload) in enumerate(events):
        if kind == 1:
            i, j, t = payload
            if j == 0:  # a statement begins
                if buf:
                    lines.append(buf)
                if lines and t.line > last_line + 1:
                    lines.append("")
                buf = t.text
                aligned = t.column == 1
            elif not buf:  # continuing a statement after a comment
                buf = INDENT + t.text
                aligned = t.column == len(INDENT) + 1
            else:
                buf += (" " if prev.after and t.before else "") + t.text
            prev = t
            last_line = t.end_line
            continue
        c = payload
        comment = str(c).rstrip()
        if prev is not None and c.line == last_line and buf:  # trailing
            pad = max(c.column - 1 - len(buf), 2) if aligned else 2
            lines.append(buf + " " * pad + comment)
            buf = ""
        else:  # on its own line
            if buf:
                lines.append(buf)
                buf = ""
            inside = (prev is not None and k + 1 < len(events) and events[k + 1][1] == 1
                      and events[k + 1][2][1] != 0)
            if inside:
                lines.append(INDENT + comment)
            else:
                if lines and c.line > last_line + 1:
                    lines.append("")
                lines.append(comment)
        last_line = c.line
    if buf:
        lines.append(buf)
    out = "\n".join(lines) + "\n"
    _check_same_meaning(program, out, file)
    return out


# -------------------------------------------------------------- meaning preserved

def syntax_fingerprint(program) -> list:
    """The syntax tree without its spans, flattened in preorder (no recursion): two files
    mean the same when their fingerprints are equal."""
    out: list = []
    stack: list = [program.statements]
    while stack:
        node = stack.pop()
        if isinstance(node, tuple):
            out.append(("tuple", len(node)))
            stack.extend(reversed(node))
        elif is_dataclass(node):
            out.append(type(node).__name__)
            stack.extend(reversed([getattr(node, f.name) for f in fields(node)
                                   if f.name != "span"]))
        else:
            out.append(node)
    return out


def _check_same_meaning(program, formatted: str, file: str) -> None:
    again = parse(formatted, file)
    if syntax_fingerprint(again) != syntax_fingerprint(program):  # pragma: no cover - a bug
        raise AssertionError("the formatter changed the meaning of the file; please report it")


def is_formatted(text: str, file: str = "<input>") -> bool:
    return format_text(text, file) == text


__all__ = ["format_text", "is_formatted", "syntax_fingerprint", "LAYOUT", "grammar_rule_names",
           "MbslError"]
