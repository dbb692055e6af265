"""The mechanism layer: bodies, points and joints, lowered to Φ.

``model.py`` builds and validates the static model (names, coordinates, the
joint graph and its spanning tree); a geometry lowers it to variables and
equations (``planar.py``). This module is the glue the lowerer calls: which
quantities the file asks to be variables, their bounds, and the names they
resolve to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from ..errors import MbslError, Span
from .model import (DIRECTIONS, GROUND, JOINT_VARIABLE, PATCH_PARAMETERS, Model,  # noqa: F401
                    ModelBuilder)


def geometry_lowering(geometry: str):
    """The lowering class of a geometry ("planar", "spatial"), imported where a file
    declares a mechanism: a file of equations does not compile them (lowering.py,
    planar.py and spatial.py, about 0.03 s of every mbslc start-up without bytecode)."""
    if geometry == "planar":
        from .planar import PlanarLowering
        return PlanarLowering
    from .spatial import SpatialLowering
    return SpatialLowering

COORDINATES = ("x", "y", "z")


@dataclass(frozen=True)
class Mechanism:
    """The model and what its lowering made of it: carried in the IR for the targets."""

    model: Model
    quantities: dict  # quantity name ("P.x", "B.angle", "J") -> Quantity
    class_angles: dict  # body -> (cos, sin) variable names, or None for a fixed orientation
    # what a picture shows, as expressions in the system's variables and constants:
    # {"bodies": {body: [(label, (x, y))]}, "joints": [(name, kind, (x, y), (x, y))],
    #  "points": [(name, body, (x, y))]}; given as a function computing it, made where it
    # is first used (only draw and trace --draw use it: a 1000-link chain's picture
    # coordinates are half a million terms, 48 of the compiler's 65 s)
    make_drawing: object
    # joint constraints the formulation writes no equation for because the rest of the
    # mechanism implies them identically (joint name, why), in the order found: the
    # Grübler–Kutzbach count removes them, the configuration space does not
    implied: tuple = ()
    # locate(body, coords): the world coordinates (expressions in the system's variables) of
    # a point given in a body's frame; the lowering's, None where there is none
    locate: object = None
    # shapes a front end keeps for pictures (the links of a CuikSuite .world file): (kind,
    # body, radius or None, points in the body's frame, label), kind "cylinder" (its two
    # points), "sphere" (its centre), "box" (its eight corners) or "line" (two points). The
    # drawing gives them in world coordinates, as "shapes": (kind, body, radius, points,
    # label)
    shapes: tuple = ()

    @property
    def drawing(self) -> dict:
        made = self.__dict__.get("_drawing")
        if made is None:
            made = self.make_drawing() if callable(self.make_drawing) else self.make_drawing
            if self.shapes and self.locate is not None:
                made = dict(made, shapes=[
                    (kind, body, radius, [self.locate(body, p) for p in points], label)
                    for kind, body, radius, points, label in self.shapes])
            object.__setattr__(self, "_drawing", made)
        return made

    def angles_at(self, joints: dict) -> dict:
        """The IR angles' values (name -> radians) at given joint angles (joint -> radians).

        A revolute joint's angle is its own IR angle, or (in a chain of parallel axes, or a
        planar loop) a difference of its bodies' angles: each given joint is one linear
        equation in the IR angles, solved together; an angle they do not determine is an
        error."""
        import numpy as np
        exprs = [(self.quantities[name].expr, value) for name, value in joints.items()]
        symbols = sorted({s for e, _ in exprs for s in e.free_symbols}, key=lambda s: s.name)
        if not symbols:
            return {}
        a = np.array([[float(e.coeff(s)) for s in symbols] for e, _ in exprs])
        b = np.array([float(v) for _, v in exprs])
        x, _, rank, _ = np.linalg.lstsq(a, b, rcond=None)
        if rank < len(symbols):
            raise ValueError("the given joint angles do not determine every angle: "
                             + ", ".join(s.name for s in symbols))
        return {s.name: float(v) for s, v in zip(symbols, x)}

    def variables_of(self, name: str) -> tuple[str, ...]:
        q = self.quantities.get(name)
        return q.variables if q is not None else ()


class Names:
    """The names of a model's elements before it is built (bodies, points, joints)."""

    def __init__(self, statements, geometry: Optional[str]):
        from .. import syntax as S
        self.geometry = geometry
        self.bodies: dict[str, Span] = {}
        self.points: dict[str, Span] = {}
        self.joints: dict[str, tuple[str, Span]] = {}
        if geometry is None:
            return
        for st in statements:
            if isinstance(st, S.BodyDecl):
                self.bodies[st.name.name] = st.name.span
            elif isinstance(st, S.PointDef):
                self.points[st.name.name] = st.name.span
            elif isinstance(st, S.JointStmt):
                self.joints[st.name.name] = (st.kind, st.name.span)

    @property
    def dim(self) -> int:
        return 2 if self.geometry == "planar" else 3

    def universal_angle(self, name: str) -> bool:
        """J_1 or J_2 of a universal joint J."""
        base, _, k = name.rpartition("_")
        return k in ("1", "2") and base in self.joints and self.joints[base][0] == "universal"

    def patch_parameter(self, name: str) -> bool:
        """J_u or J_v of a patch joint J."""
        base, _, k = name.rpartition("_")
        return k in PATCH_PARAMETERS and base in self.joints and self.joints[base][0] == "patch"

    def is_distance_joint(self, name: str) -> bool:
        return name in self.joints and JOINT_VARIABLE[self.joints[name][0]] == "distance"

    def is_angle_joint(self, name: str) -> bool:
        return (name in self.joints and JOINT_VARIABLE[self.joints[name][0]] == "angle") \
            or self.universal_angle(name)

    def is_element(self, name: str) -> bool:
        return name == GROUND and self.geometry is not None or name in self.bodies \
            or name in self.points or name in self.joints or self.universal_angle(name) \
            or self.patch_parameter(name)

    def key(self, name: str, span: Optional[Span], file: str) -> Optional[str]:
        """The quantity a name stands for ("P.x", "B.angle", "J", "P", "B"), None if the
        name is not the mechanism's. P_x works for P.x (the command line's form)."""
        if self.geometry is None:
            return None
        if "." not in name:
            if name in self.joints or name in self.points or name in self.bodies \
                    or self.universal_angle(name) or self.patch_parameter(name):
                return name
            if name == GROUND:
                return name
            base, _, attr = name.rpartition("_")
            if attr in COORDINATES and (base in self.points or base in self.bodies):
                return self.key(f"{base}.{attr}", span, file)
            return None
        base, attr = name.split(".", 1)
        if base in self.points:
            what = f"point '{base}'"
            valid = COORDINATES[: self.dim]
        elif base in self.bodies or base == GROUND:
            what = f"body '{base}'"
            valid = COORDINATES[: self.dim] + (("angle",) if self.geometry == "planar"
                                               else ("orientation",) + DIRECTIONS)
        elif base in self.joints:
            raise MbslError(f"'{name}': joint '{base}' has no quantities of its own; its "
                            f"variable is '{base}' itself", span, file=file)
        else:
            import difflib
            close = difflib.get_close_matches(base, sorted(list(self.points) + list(self.bodies)),
                                              n=1)
            hint = f"; did you mean '{close[0]}.{attr}'?" if close else ""
            raise MbslError(f"'{name}' names no quantity: '{base}' is not a declared point or "
                            f"body" + hint, span, file=file)
        if attr == "z" and self.geometry == "planar":
            raise MbslError(f"'.z' in a planar mechanism: a planar {what.split()[0]} has .x and "
                            ".y only", span, file=file)
        if attr in DIRECTIONS and self.geometry == "planar":
            raise MbslError(f"'.{attr}' in a planar mechanism: a planar body's orientation "
                            f"is its angle, {base}.angle", span, file=file)
        if attr == "orientation" and self.geometry == "planar":
            raise MbslError(f"'.orientation' in a planar mechanism: a planar body's orientation "
                            f"is its angle, {base}.angle", span, file=file)
        if attr == "angle" and self.geometry == "spatial" and base not in self.points:
            raise MbslError(f"'.angle' in a spatial mechanism: a spatial body's orientation is "
                            f"{base}.orientation", span, file=file)
        if attr not in valid:
            raise MbslError(f"'{name}' names no quantity: {what} has "
                            + ", ".join(f"'.{v}'" for v in valid), span, file=file)
        if base == GROUND:
            raise MbslError(f"'{name}': the ground is the fixed world frame; its pose is not a "
                            "variable", span, file=file)
        return name

    def expand(self, key: str) -> list[str]:
        """The scalar quantities of a key: P -> P.x, P.y; B -> B.x, B.y, B.angle."""
        coords = COORDINATES[: self.dim]
        if key in self.points:
            return [f"{key}.{c}" for c in coords]
        if key in self.bodies:
            out = [f"{key}.{c}" for c in coords]
            out.append(f"{key}.angle" if self.geometry == "planar" else f"{key}.orientation")
            return out
        return [key]
