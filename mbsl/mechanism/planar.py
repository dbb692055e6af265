"""The planar geometry: a :class:`Model` lowered to variables and equations of Φ.

The formulation (spec/mbsl-mechanisms.md section 2):

- **Orientation.** Bodies joined by prismatic joints keep one orientation, so
  they share one angle (a union of bodies; the ground's and the translating
  bodies' is fixed). Each other class has one absolute angle, present through
  its cosine and sine variables and their circle: one degree of freedom, no
  redundant equation. A class joined to a fixed one by a revolute joint J
  takes J's name (its variables are J's, ``c_J``, ``s_J``), so ``limit J``
  is a plain angle limit; elsewhere the class is named after its first body.
  A revolute joint never constrains an orientation.
- **Joint angles as variables.** A revolute joint whose angle must be a
  variable (a role, a ``bound``, a ``section``, ``--wrt`` or ``as`` names it)
  gets its own angle with a circle and the angle of one of its bodies is
  defined from it, ``θ₂ = θ₁ + J`` (two product equations, no circle: the
  angle stays one-dimensional, so the zero-row rule applies to J's circle).
  Where both bodies' angles are already fixed by others (a loop), J's
  cosine and sine are defined by ``cos(θ₂ − θ₁)``, ``sin(θ₂ − θ₁)`` alone.
- **Closures**: a revolute joint off the tree equates its two end points (2
  equations); a prismatic one puts the second end on the first end's line (2
  equations and its distance variable); positions, legs, rods and ranges are
  the shared part (``lowering.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import sympy

from ..errors import MbslError, Note
from ..ir import Angle, Origin
from .lowering import ONE, ZERO, Lowering, Quantity
from .model import GROUND, Joint


@dataclass
class ClassAngle:
    """The orientation of a class of bodies (those joined by prismatic joints)."""

    members: list[str]
    fixed: bool
    angle: Optional[str] = None  # the IR angle's name
    cos: Optional[str] = None
    sin: Optional[str] = None
    defined_by: Optional[tuple[str, str, int]] = None  # (joint, other class, sign)
    origin: Optional[Origin] = None


class PlanarLowering(Lowering):
    """The planar geometry: one angle per orientation class."""

    def orientation(self):
        m = self.m
        self._defined_joint: list[Joint] = []
        classes: dict[str, ClassAngle] = {}
        for b in m.bodies:
            rep = self.class_of[b.name]
            cls = classes.setdefault(rep, ClassAngle([], rep in self.fixed))
            cls.members.append(b.name)
        self.classes = classes
        # joint angles that must be variables, in source order
        self.joint_angle: dict[str, str] = {}  # revolute joint -> its IR angle's name
        comp = {c: ("fixed" if cls.fixed else c) for c, cls in classes.items()}

        def comp_find(c):
            while comp[c] != c and comp[c] != "fixed":
                c = comp[c]
            return comp[c] if comp[c] == "fixed" else c

        needed = [j for j in m.joints if j.kind == "revolute"
                  and (j.name in self.required or j.names is not None)]
        for j in needed:
            a, b = self.class_of[j.first.body], self.class_of[j.second.body]
            ca, cb = classes[a], classes[b]
            if a == b or (ca.fixed and cb.fixed):
                why = ("both its bodies keep the ground's orientation" if ca.fixed else
                       "its bodies keep one orientation through prismatic joints")
                span = self.required.get(j.name) or j.names_span or j.span
                raise MbslError(f"the angle of revolute joint '{j.name}' is constant: {why}",
                                span, [Note("the joint is declared here", j.span)])
            cos, sin = j.names or (f"c_{j.name}", f"s_{j.name}")
            free_b = not cb.fixed and cb.defined_by is None and cb.angle is None
            free_a = not ca.fixed and ca.defined_by is None and ca.angle is None
            if comp_find(a) != comp_find(b) and (free_b or free_a):
                child, other, sign = (b, a, 1) if free_b else (a, b, -1)
                cc, co = classes[child], classes[other]
                if co.fixed and sign == 1:
                    # the child turns with the joint alone: its angle is the joint's
                    cc.angle, cc.cos, cc.sin = j.name, cos, sin
                    cc.origin = self._ground_joint_origin(j, child)
                    self.joint_angle[j.name] = j.name
                else:
                    self.angles.append(Angle(j.name, cos, sin, self.joint_origin(j, "angle of")))
                    self.joint_angle[j.name] = j.name
                    cc.defined_by = (j.name, other, sign)
                comp[comp_find(child)] = comp_find(other)
            else:
                # both orientations are fixed by others: J's cosine and sine are defined
                self.angles.append(Angle(j.name, cos, sin, self.joint_origin(j, "angle of"),
                                         defined=True))
                self.joint_angle[j.name] = j.name
                self._defined_joint.append(j)
        # name the remaining free classes: after a joint to the ground, else a body
        to_ground: dict[str, list[Joint]] = {}  # class -> revolute joints from the ground
        for j in m.joints:
            if j.kind == "revolute" and self.class_of[j.first.body] == self.fixed_rep():
                to_ground.setdefault(self.class_of[j.second.body], []).append(j)
        for rep, cls in classes.items():
            if cls.fixed or cls.angle is not None:
                continue
            if cls.defined_by is None:
                # J = θ(second) − θ(first): the class's angle is J itself when the class is
                # J's second body and the first is fixed
                ground_joint = next((j for j in to_ground.get(rep, ())
                                     if j.name not in self.joint_angle), None)
                if ground_joint is not None:
                    cls.angle = ground_joint.name
                    cls.cos, cls.sin = ground_joint.names or (f"c_{ground_joint.name}",
                                                              f"s_{ground_joint.name}")
                    cls.origin = self._ground_joint_origin(ground_joint, rep)
                    self.joint_angle[ground_joint.name] = ground_joint.name
                    continue
            body = self.m.body(rep)
            cls.angle, cls.cos, cls.sin = rep, f"c_{rep}", f"s_{rep}"
            cls.origin = Origin("mechanism", f"angle of body {rep}", body.span)

    def _ground_joint_origin(self, j: Joint, rep: str) -> Origin:
        """A class turned by a joint from a fixed body: the joint's angle is the class's."""
        return Origin("mechanism", f"angle of revolute {j.name} = angle of body {rep}", j.span)

    def class_angle_names(self) -> dict:
        """body -> (cos, sin) of its angle, or None for a fixed orientation."""
        out = {}
        for b in self.m.bodies:
            cls = self.classes[self.class_of[b.name]]
            out[b.name] = None if cls.fixed else (cls.cos, cls.sin)
        return out

    def fixed_rep(self) -> Optional[str]:
        return self.class_of[GROUND]

    def rot(self, body: str):
        """(cos, sin) symbols of a body's angle, or None when its orientation is fixed."""
        cls = self.classes[self.class_of[body]]
        if cls.fixed:
            return None
        return sympy.Symbol(cls.cos), sympy.Symbol(cls.sin)

    def class_combination(self, body: str) -> sympy.Expr:
        cls = self.classes[self.class_of[body]]
        return ZERO if cls.fixed else sympy.Symbol(cls.angle)

    def joint_combination(self, j: Joint) -> sympy.Expr:
        if j.name in self.joint_angle:
            return sympy.Symbol(self.joint_angle[j.name])
        return self.class_combination(j.second.body) - self.class_combination(j.first.body)

    def rotate(self, cls: str, vec) -> list:
        c, s = sympy.Symbol(self.classes[cls].cos), sympy.Symbol(self.classes[cls].sin)
        vx, vy = vec
        return [c * vx - s * vy, s * vx + c * vy]

    # ------------------------------------------------------------ variables
    def _angle_names(self) -> set:
        """The names of self.angles, kept in step as it grows (a scan per body was
        quadratic in a chain's length)."""
        seen, names = getattr(self, "_angle_name_set", (0, set()))
        names.update(a.name for a in self.angles[seen:])
        self._angle_name_set = (len(self.angles), names)
        return names

    def emit_rotation_variables(self, body):
        cls = self.classes[self.class_of[body.name]]
        if self.class_of[body.name] == body.name and not cls.fixed:
            if cls.angle not in self._angle_names():
                self.angles.append(Angle(cls.angle, cls.cos, cls.sin, cls.origin,
                                         defined=cls.defined_by is not None))
            self.unit_var(cls.cos, "cos", cls.origin)
            self.unit_var(cls.sin, "sin", cls.origin)

    def emit_joint_variables(self, j: Joint):
        if j.name in self.joint_angle and not any(
                c.angle == j.name for c in self.classes.values()):
            a = next(a for a in self.angles if a.name == j.name)
            self.unit_var(a.cos, "cos", a.origin)
            self.unit_var(a.sin, "sin", a.origin)

    # ------------------------------------------------------------ equations
    def emit_rotation_equations(self):
        # orientations defined through joint angles, in body order
        for rep, cls in self.classes.items():
            if cls.defined_by is None:
                continue
            jname, other, sign = cls.defined_by
            j = self.m.joint(jname)
            ca, sa = self.rot(other) or (ONE, ZERO)
            cj, sj = sympy.Symbol(self.angle_named(jname).cos), \
                sympy.Symbol(self.angle_named(jname).sin)
            c, s = sympy.Symbol(cls.cos), sympy.Symbol(cls.sin)
            base = "" if self.classes[other].fixed else f"angle({other}) "
            turn = (f"{'+ ' if base else ''}{jname}" if sign > 0
                    else f"{'- ' if base else '-'}{jname}")
            origin = Origin("mechanism", f"angle of body {rep} through revolute {jname}: "
                                         f"angle({rep}) = {base}{turn}", j.span)
            # θ = θ_other + sign·J
            self.eq(c - (ca * cj - sign * sa * sj), origin, f"{cls.cos} = cos of {rep}'s angle")
            self.eq(s - (sa * cj + sign * ca * sj), origin, f"{cls.sin} = sin of {rep}'s angle")
    def close_orientation(self, joint: Joint, origin: Origin):
        """A planar revolute joint constrains no orientation."""

    def joint_equations(self, j: Joint):
        if j in self._defined_joint:
            a = self.angle_named(j.name)
            combo_c, combo_s = self.relative(j)
            second, first = (self.class_of[b] for b in (j.second.body, j.first.body))
            rel = " - ".join(f"angle({c})" for c in (second, first)
                             if not self.classes[c].fixed)
            if self.classes[second].fixed:
                rel = "-" + rel
            origin = Origin("mechanism", f"angle of revolute {j.name}: {j.name} = {rel}", j.span)
            self.eq(sympy.Symbol(a.cos) - combo_c, origin, f"{a.cos} = cos({j.name})")
            self.eq(sympy.Symbol(a.sin) - combo_s, origin, f"{a.sin} = sin({j.name})")

    def angle_named(self, name: str) -> Angle:
        for a in self.angles:
            if a.name == name:
                return a
        cls = next(c for c in self.classes.values() if c.angle == name)
        return Angle(name, cls.cos, cls.sin, cls.origin)

    def relative(self, j: Joint):
        """cos and sin of θ(second) − θ(first), in the classes' variables."""
        r1, r2 = self.rot(j.first.body), self.rot(j.second.body)
        c1, s1 = r1 if r1 else (ONE, ZERO)
        c2, s2 = r2 if r2 else (ONE, ZERO)
        return c2 * c1 + s2 * s1, s2 * c1 - c2 * s1

    # ----------------------------------------------------------- quantities
    def orientation_quantities(self):
        for b in self.m.bodies[1:]:
            cls = self.classes[self.class_of[b.name]]
            self.quantities[f"{b.name}.angle"] = Quantity(
                "angle", self.class_combination(b.name), () if cls.fixed else (cls.cos, cls.sin))
        for j in self.m.joints:
            if j.kind == "revolute":
                names = ()
                if j.name in self.joint_angle:
                    a = self.angle_named(j.name)
                    names = (a.cos, a.sin)
                self.quantities[j.name] = Quantity("angle", self.joint_combination(j), names)
        for name, span in self.required.items():
            q = self.quantities.get(name)
            if q is not None and q.kind == "angle" and not q.variables and name not in self.soft:
                base = name.split(".")[0]
                raise MbslError(f"body '{base}' keeps the ground's orientation: its angle is "
                                "constant, not a variable", span)
