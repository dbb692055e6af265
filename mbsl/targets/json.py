"""The json target: the final IR for tooling (names, ranges, equations as text), and the
mechanism it was derived from (bodies, points, joints, quantities), if any."""

from __future__ import annotations

import json

import sympy

from .. import __version__
from ..ir import System
from .base import Target, TargetOptions


def _span(span):
    if span is None:
        return None
    return {"line": span.line, "column": span.column, "end_line": span.end_line,
            "end_column": span.end_column}


def _expr(e) -> str:
    return sympy.sstr(e, order="lex")


def _anchor(a) -> dict:
    return {"body": a.body, "coords": [_expr(c) for c in a.coords], "point": a.point}


def _joint_quantity(mech, j) -> tuple[list, object]:
    """A joint's emitted variables and its value (an angle: a combination of the system's
    angles, θ(second) − θ(first)); none for a joint without a variable."""
    q = mech.quantities.get(j.name)
    return (list(q.variables), _expr(q.expr)) if q is not None else ([], None)


def mechanism_dict(mech) -> dict:
    """The mechanism a system was derived from: the model (geometry, bodies, points, joints,
    the spanning tree and the loop closures) and its quantities (name -> kind, value,
    emitted variables), every expression in the system's variables and constants."""
    m = mech.model
    tree = {e.joint: e for e in m.tree}
    bodies = []
    for b in m.bodies:
        edge = m.parent_edge(b.name)
        pose = {}
        if b.name != "ground":
            pose = {axis: _expr(mech.quantities[f"{b.name}.{axis}"].expr)
                    for axis in "xyz"[: m.dim] if f"{b.name}.{axis}" in mech.quantities}
        orientation = mech.class_angles.get(b.name)
        body = {"name": b.name, "translating": b.translating,
                "floating": m.is_floating(b.name),
                "parent_joint": edge.joint if edge else None,
                "orientation": list(orientation) if orientation else None,
                "position": pose, "span": _span(b.span)}
        rotation = mech.quantities.get(f"{b.name}.orientation")
        if rotation is not None:
            # the frame R = [u v w] (rows of the matrix) in the system's variables: its own
            # (named in "orientation"), or a frame turned from another one's, or constants
            body["rotation"] = [[_expr(rotation.expr[i, k]) for k in range(3)]
                                for i in range(3)]
        bodies.append(body)
    points = []
    for p in m.points:
        world = {axis: mech.quantities[f"{p.name}.{axis}"]
                 for axis in "xyz"[: m.dim] if f"{p.name}.{axis}" in mech.quantities}
        points.append({"name": p.name, "body": p.anchor.body,
                       "coords": [_expr(c) for c in p.anchor.coords],
                       "world": {a: _expr(q.expr) for a, q in world.items()},
                       "variables": [v for q in world.values() for v in q.variables],
                       "span": _span(p.span)})
    joints = []
    for j in m.joints:
        options = {}
        if j.along:
            options["along"] = [_expr(c) for c in j.along]
        if j.axis:
            options["axis"] = [_expr(c) for c in j.axis]
        if j.axes:
            options["axes"] = [[_expr(c) for c in ax] for ax in j.axes]
        if j.length is not None:
            options["length"] = _expr(j.length)
        if j.names is not None:
            options["as"] = list(j.names)
        edge = tree.get(j.name)
        variables, value = _joint_quantity(mech, j)
        joints.append({"name": j.name, "kind": j.kind, "first": _anchor(j.first),
                       "second": _anchor(j.second), "options": options,
                       "role": "tree" if edge else "closure",
                       "parent": edge.parent if edge else None,
                       "child": edge.child if edge else None,
                       "variables": variables, "value": value, "span": _span(j.span)})
    quantities = {name: {"kind": q.kind, "expr": _expr(q.expr), "variables": list(q.variables)}
                  for name, q in sorted(mech.quantities.items())}
    mobility, count = m.grubler()
    return {"geometry": m.geometry, "bodies": bodies, "points": points, "joints": joints,
            "tree": [{"joint": e.joint, "parent": e.parent, "child": e.child} for e in m.tree],
            "closures": list(m.closures), "roots": list(m.roots),
            "quantities": quantities,
            "mobility": {"grubler": mobility, "count": count}}


def to_dict(system: System, source_name: str = "") -> dict:
    rank = system.rank
    return {
        "mbslc": __version__,
        "name": system.name,
        "source": source_name or system.file,
        "constants": [{"name": c.name, "value": sympy.sstr(c.value),
                       "float": float(sympy.N(c.value, 30))} for c in system.constants],
        "angles": [{"name": a.name, "cos": a.cos, "sin": a.sin, "circle": not a.defined,
                    "origin": a.origin.description, "span": _span(a.origin.span)}
                   for a in system.angles],
        "variables": [{"name": v.name, "kind": v.kind, "block": v.block,
                       "lo": sympy.sstr(v.lo), "hi": sympy.sstr(v.hi),
                       "origin": v.origin.description, "span": _span(v.origin.span)}
                      for v in system.variables],
        "equations": [{"expr": sympy.sstr(e.expr, order="lex"), "relation": e.relation,
                       "kind": e.kind, "block": e.block, "note": e.note,
                       "origin": e.origin.description, "span": _span(e.origin.span)}
                      for e in system.equations],
        "outputs": list(system.outputs),
        "inputs": list(system.inputs),
        "wrt": list(system.wrt) if system.wrt is not None else None,
        "z": list(rank.z) if rank else None,
        "multipliers": [{"name": n, "row": row + 1} for n, row in rank.multipliers] if rank else [],
        "rows_without_multiplier": [r + 1 for r in rank.rows_without_multiplier] if rank else [],
        "eliminated": [{"variable": v, "value": sympy.sstr(e)} for v, e in system.eliminated],
        "counts": {"equations": system.n_equations, "variables": system.n_variables,
                   "expected_dimension": system.expected_dimension},
        "passes": list(system.passes),
        "mechanism": mechanism_dict(system.mechanism) if system.mechanism is not None else None,
    }


def render(system: System, options: TargetOptions) -> str:
    return json.dumps(to_dict(system, options.source_name), indent=2, sort_keys=False) + "\n"


TARGET = Target("json", "the final IR as JSON, for tooling", ".json", render)
