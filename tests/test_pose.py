"""A spatial body's pose, orientation and frame axes as variables of interest.

`output B` / `singular wrt B` for a spatial body mean its pose on SE(3), `B.orientation`
its rotation on SO(3), `B.x_axis` (y, z) one frame axis on S^2: the rank conditions are
those of the map from C to that manifold (mechanisms spec, section 3). Checked against
the geometry, computed here without the compiler:

- the PUMA-like 6R arm (examples/puma_arm.mbs): Φ = 0 by forward kinematics, σ_min of
  dΦ_z (the rows with a multiplier) zero exactly where the 6x6 geometric Jacobian is
  singular (the textbook's wrist, elbow and shoulder families) and clearly positive
  elsewhere; `check` says dimension 5 with no degenerate block; the traced section is
  exactly the three families, both ways;
- a 5-DOF arm with a tool point and the tool axis (R^3 x S^2): singular where the 6x5
  Jacobian of (point, axis) loses rank;
- an orientation alone (SO(3)) of a wrist: singular at the wrist's gimbal lock only.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import re

import numpy as np
import pytest

from conftest import EXAMPLES
from mbsl.driver import compile_text
from mbsl.errors import MbslError
from mbsl.numeric import PHI_KINDS, NumericSystem
from mbsl.passes import Options
from mbsl.report import check_report, degeneracy_report
from mbsl.trace import AngleSum, named_column, system_angles, trace

X, Y, Z = np.eye(3)
A2, D3, D4 = 0.43, 0.15, 0.38
PUMA = (EXAMPLES / "puma_arm.mbs").read_text()
PUMA_NO_SECTION = "\n".join(line for line in PUMA.splitlines()
                            if not line.startswith("section"))


def rot(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def frame(prefix: str, r: np.ndarray) -> dict:
    return {f"{prefix}_{a}{c}": r[i, k] for k, a in enumerate("uvw")
            for i, c in enumerate("xyz")}


def relative_smin(m: np.ndarray) -> float:
    s = np.linalg.svd(m, compute_uv=False)
    return float(s[-1] / s[0])


class Phi:
    """Φ and dΦ_z of a compiled system, evaluated at a configuration given by name."""

    def __init__(self, system):
        rows = [i for i, e in enumerate(system.equations)
                if e.kind in PHI_KINDS and e.relation == "="]
        q = [v.name for v in system.variables if v.kind not in ("multiplier", "aux")]
        self.num = NumericSystem.from_system(system, equations=rows, variables=q)
        self.z = [self.num.index(n) for n in system.rank.z]
        mult = {row for _, row in system.rank.multipliers}
        self.zrows = [k for k, row in enumerate(rows) if row in mult]

    def vector(self, values: dict) -> np.ndarray:
        missing = sorted(set(self.num.names) - set(values))
        assert not missing, f"missing {missing}"
        return np.array([float(values[n]) for n in self.num.names])

    def residual(self, values: dict) -> float:
        return self.num.residual(self.vector(values))

    def smin_z(self, values: dict) -> float:
        j = self.num.J(self.vector(values))
        return relative_smin(j[np.ix_(self.zrows, self.z)])


# ------------------------------------------------------------------- the 6R arm
def puma_fk(q) -> tuple[dict, np.ndarray]:
    """The arm's variables at joint angles q, and its 6x6 geometric Jacobian (columns
    [a_i x (p - o_i); a_i], a_i the world axis of joint i through o_i, p the hand)."""
    axes = (Z, Y, Y, X, Y, X)
    offsets = (np.zeros(3), np.zeros(3), np.array([A2, D3, 0]), np.array([D4, 0, 0]),
               np.zeros(3), np.zeros(3))
    names = ("waist", "upper", "fore", "wrist1", "wrist2", "hand")
    r, p = np.eye(3), np.zeros(3)
    out, cols = {}, []
    for k, (axis, off, name, t) in enumerate(zip(axes, offsets, names, q)):
        p = p + r @ off
        world_axis = r @ axis
        cols.append((world_axis, p.copy()))
        r = r @ rot(axis, t)
        out.update({f"c_j{k + 1}": np.cos(t), f"s_j{k + 1}": np.sin(t)})
        if name != "waist":  # the waist turns from the ground: no variables of its own
            out.update(frame(name, r))
    # the forearm's angle about the shoulder's axis (j3's is parallel): j2 + j3
    out.update({"c_fore": np.cos(q[1] + q[2]), "s_fore": np.sin(q[1] + q[2])})
    out.update({"hand_x": p[0], "hand_y": p[1], "hand_z": p[2], "d_j6": 1.0})
    jac = np.array([np.concatenate([np.cross(a, p - o), a]) for a, o in cols]).T
    return out, jac


def textbook_factors(q) -> tuple[float, float, float]:
    """The wrist, elbow and shoulder factors of det J, each zero on its family."""
    return (np.sin(q[4]), np.sin(q[2]), A2 * np.cos(q[1]) + D4 * np.cos(q[1] + q[2]))


@pytest.fixture(scope="module")
def puma():
    return compile_text(PUMA_NO_SECTION, "puma_arm.mbs")


def test_pose_of_interest_gets_six_rows_without_multiplier(puma):
    # 12 coordinates of interest, 6 of their rows ("this is a rotation") in them alone
    rank = puma.rank
    assert len(rank.wrt) == 12
    assert len(rank.rows_without_multiplier) == 6
    assert {puma.equations[i].note for i in rank.rows_without_multiplier} == {
        "u.u = 1", "v.v = 1", "u.v = 0", "wx = (u x v)x", "wy = (u x v)y", "wz = (u x v)z"}
    assert rank.expected_dimension == 5


def test_check_says_dimension_five_and_no_degenerate_block(puma):
    numeric, warnings = degeneracy_report(puma)
    report = check_report(puma, numeric, len(warnings))
    # the forearm's frame keeps its expressions (a new layer on single products): 37 rows
    # of Phi, 31 of them with a z entry
    assert "expected dimension: 5 (nu + ne' - ne - 1 = 12 + 31 - 37 - 1)" in report
    assert "rank dPhi_q: 37 = ne (no redundant equation)" in report
    assert "mobility (numerical): 6" in report
    assert re.search(r"multiplier block dPhi_z: rank 31 = ne' \(generically full", report)
    assert not warnings and not puma.warnings


def test_puma_phi_holds_at_forward_kinematics(puma):
    p = Phi(puma)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, (20, 6)):
        assert p.residual(puma_fk(q)[0]) < 1e-12


def test_puma_singular_exactly_where_the_geometric_jacobian_is(puma):
    p = Phi(puma)
    rng = np.random.default_rng(7)
    generic = 0
    for q in rng.uniform(-np.pi, np.pi, (60, 6)):
        values, jac = puma_fk(q)
        geometric, ours = relative_smin(jac), p.smin_z(values)
        if geometric > 1e-2:
            generic += 1
            assert ours > 1e-4, (q, geometric, ours)
        # the two measures vanish together: near-singular poses are near-singular for both
        assert (geometric < 1e-3) <= (ours < 1e-2)
    assert generic >= 40
    # on each textbook family, both vanish
    for k in range(10):
        q = rng.uniform(-np.pi, np.pi, 6)
        wrist = q.copy()
        wrist[4] = (0.0, np.pi)[k % 2]
        elbow = q.copy()
        elbow[2] = (0.0, np.pi)[k % 2]
        shoulder = q.copy()
        # a2 cos j2 + d4 cos(j2 + j3) = 0, solved for j2 at this j3
        j3 = q[2]
        shoulder[1] = np.arctan2(A2 + D4 * np.cos(j3), D4 * np.sin(j3)) + (0, np.pi)[k % 2]
        for name, qq in (("wrist", wrist), ("elbow", elbow), ("shoulder", shoulder)):
            values, jac = puma_fk(qq)
            assert min(abs(f) for f in textbook_factors(qq)) < 1e-12, name
            assert relative_smin(jac) < 1e-12, name
            assert p.smin_z(values) < 1e-10, name


@pytest.fixture(scope="module")
def puma_section_trace():
    system = compile_text(PUMA, "puma_arm.mbs")
    num = NumericSystem.from_system(system)
    result = trace(num, 200, 0.05, 0)
    # the joint angles at the traced points: variables, or (j3, after the parallel j2)
    # the difference of two bodies' angles
    angles = system_angles(system)
    assert isinstance(angles["j3"], AngleSum) and dict(angles["j3"]) == {"fore": 1, "j2": -1}
    result.joints = np.array([named_column(num.names, result.points, f"j{k}", angles)
                              for k in range(1, 7)]).T
    return num, result


SECTION = {0: 0.3, 1: 0.5, 3: 0.2, 5: 0.1}  # the example's section: j1, j2, j4, j6


def test_traced_section_is_on_the_textbook_families(puma_section_trace):
    num, result = puma_section_trace
    pts = result.points
    assert len(pts) > 500
    for q in result.joints:
        for k, v in SECTION.items():
            assert abs(q[k] - v) < 1e-8
        assert min(abs(f) for f in textbook_factors(q)) < 1e-6, q


def test_every_textbook_curve_of_the_section_is_traced(puma_section_trace):
    """Each family's curves in the section, along their whole length, are near traced
    points: the wrist lines j5 = 0, pi; the elbow lines j3 = 0, pi; the shoulder lines
    j3 = ±acos(-a2 cos j2 / d4) - j2 (at j2 = 0.5: 2.524 and 2.760)."""
    num, result = puma_section_trace
    traced = result.joints[:, [2, 4]]

    def near(j3, j5):
        d = np.abs(traced - [j3, j5])
        d = np.minimum(d, 2 * np.pi - d)  # angles wrap
        return np.min(np.max(d, axis=1)) < 0.1

    j2 = SECTION[1]
    c = np.arccos(-A2 * np.cos(j2) / D4)
    shoulder = [(c - j2) % (2 * np.pi), (-c - j2) % (2 * np.pi)]
    assert np.allclose(sorted(shoulder), [2.5236, 2.7596], atol=1e-4)
    grid = np.linspace(-np.pi, np.pi, 60)
    for j in grid:
        for line in (0.0, np.pi):
            assert near(j, line), ("wrist", j, line)
            assert near(line, j), ("elbow", line, j)
        for j3 in shoulder:
            assert near(j3, j), ("shoulder", j3, j)


# ----------------------------------------------------- a point and a tool axis
FIVE_R = """
mechanism five_r
spatial
const a2 = 0.43, d3 = 0.15, d4 = 0.38, t = 0.1
body waist, upper, fore, wrist1, tool
revolute j1: ground(0, 0, 0) -- waist(0, 0, 0) axis (0, 0, 1)
revolute j2: waist(0, 0, 0) -- upper(0, 0, 0) axis (0, 1, 0)
revolute j3: upper(a2, d3, 0) -- fore(0, 0, 0) axis (0, 1, 0)
revolute j4: fore(d4, 0, 0) -- wrist1(0, 0, 0) axis (1, 0, 0)
revolute j5: wrist1(0, 0, 0) -- tool(0, 0, 0) axis (0, 1, 0)
point T = tool(t, 0, 0)
output T, tool.x_axis
singular wrt outputs
"""


def five_r_fk(q) -> tuple[dict, np.ndarray]:
    """The 5R arm's variables and the 6x5 Jacobian of (T, the tool's x axis)."""
    axes = (Z, Y, Y, X, Y)
    offsets = (np.zeros(3), np.zeros(3), np.array([A2, D3, 0]), np.array([D4, 0, 0]),
               np.zeros(3))
    names = ("waist", "upper", "fore", "wrist1", "tool")
    r, p = np.eye(3), np.zeros(3)
    out, cols = {}, []
    for k, (axis, off, name, t) in enumerate(zip(axes, offsets, names, q)):
        p = p + r @ off
        cols.append((r @ axis, p.copy()))
        r = r @ rot(axis, t)
        out.update({f"c_j{k + 1}": np.cos(t), f"s_j{k + 1}": np.sin(t)})
        if name != "waist":
            out.update(frame(name, r))
    tip = p + r @ [0.1, 0, 0]
    axis = r[:, 0]
    out.update({"c_fore": np.cos(q[1] + q[2]), "s_fore": np.sin(q[1] + q[2])})  # j2 ∥ j3
    out.update({"T_x": tip[0], "T_y": tip[1], "T_z": tip[2], "d_j5": 1.0})
    jac = np.array([np.concatenate([np.cross(a, tip - o), np.cross(a, axis)])
                    for a, o in cols]).T
    return out, jac


def test_point_and_axis_of_interest_count_the_sphere_once():
    system = compile_text(FIVE_R, "five_r.mbs")
    # 6 coordinates of interest on R^3 x S^2: one row (u.u = 1) in them alone
    assert [system.equations[i].note for i in system.rank.rows_without_multiplier] == \
        ["u.u = 1"]
    assert system.rank.expected_dimension == 4  # a hypersurface of the 5-dimensional C
    p = Phi(system)
    rng = np.random.default_rng(3)
    generic = 0
    for q in rng.uniform(-np.pi, np.pi, (40, 5)):
        values, jac = five_r_fk(q)
        assert p.residual(values) < 1e-12
        geometric, ours = relative_smin(jac), p.smin_z(values)
        if geometric > 1e-2:
            generic += 1
            assert ours > 1e-4, (q, geometric, ours)
    assert generic >= 30
    for q5 in (0.0, np.pi):  # the tool axis along j4's: j4 moves neither T nor the axis
        q = np.append(rng.uniform(-np.pi, np.pi, 4), q5)
        values, jac = five_r_fk(q)
        assert relative_smin(jac) < 1e-12
        assert p.smin_z(values) < 1e-10


# -------------------------------------------------------- an orientation alone
WRIST = """
mechanism wrist
spatial
body w1, w2, hand
revolute j4: ground(0, 0, 0) -- w1(0, 0, 0) axis (1, 0, 0)
revolute j5: w1(0, 0, 0) -- w2(0, 0, 0) axis (0, 1, 0)
revolute j6: w2(0, 0, 0) -- hand(0, 0, 0) axis (1, 0, 0)
output hand.orientation
singular wrt outputs
"""


def test_orientation_of_interest_is_a_point_of_so3():
    system = compile_text(WRIST, "wrist.mbs")
    assert len(system.rank.wrt) == 9
    assert len(system.rank.rows_without_multiplier) == 6
    assert system.rank.expected_dimension == 2  # gimbal lock: j5 = 0, pi, any j4, j6
    p = Phi(system)
    rng = np.random.default_rng(5)
    for q in rng.uniform(-np.pi, np.pi, (20, 3)):
        w1 = rot(X, q[0])
        w2 = w1 @ rot(Y, q[1])
        hand = w2 @ rot(X, q[2])
        values = {**frame("w2", w2), **frame("hand", hand), "d_j6": 1.0}
        for k, t in zip((4, 5, 6), q):
            values.update({f"c_j{k}": np.cos(t), f"s_j{k}": np.sin(t)})
        assert p.residual(values) < 1e-12
        angular = np.array([X, w1 @ Y, w2 @ X]).T  # the three world axes
        assert (relative_smin(angular) > 1e-2) <= (p.smin_z(values) > 1e-4)
        locked = {**values, **frame("w2", w1 @ rot(Y, 0.0)),
                  **frame("hand", w1 @ rot(X, q[2])), "c_j5": 1.0, "s_j5": 0.0}
        assert p.residual(locked) < 1e-12
        assert p.smin_z(locked) < 1e-10


# --------------------------------------------------------------------- errors
@pytest.mark.parametrize("source, message", [
    ("planar\nbody b\nrevolute j: ground(0, 0) -- b(0, 0)\noutput b.x_axis\n",
     "'.x_axis' in a planar mechanism: a planar body's orientation is its angle, b.angle"),
    ("spatial\nbody b translating\nprismatic s: ground(0, 0, 0) -- b(0, 0, 0) "
     "along (1, 0, 0)\nlimit s in [0, 1]\noutput b.z_axis\n",
     "body 'b' keeps the world's orientation (it is translating): it is not a variable"),
    ("spatial\nbody b\nrevolute j: ground(0, 0, 0) -- b(0, 0, 0)\noutput b.w_axis\n",
     "'b.w_axis' names no quantity: body 'b' has '.x', '.y', '.z', '.orientation', "
     "'.x_axis', '.y_axis', '.z_axis'"),
])
def test_direction_errors(source, message):
    with pytest.raises(MbslError) as exc:
        compile_text(source, "bad.mbs")
    assert exc.value.message == message


@pytest.mark.parametrize("line, message", [
    ("section b.x_axis = 1",
     "'b.x_axis' is a direction (a unit vector), not a number: name it in a role (output, "
     "input, singular wrt)"),
    ("bound b.x_axis in [0, 1]",
     "'b.x_axis' is a direction (a unit vector): its components already range over [-1, 1]"),
])
def test_direction_is_not_a_number(line, message):
    source = f"spatial\nbody b\nrevolute j: ground(0, 0, 0) -- b(0, 0, 0)\n{line}\n"
    with pytest.raises(MbslError) as exc:
        compile_text(source, "bad.mbs")
    assert exc.value.message == message


def test_z_axis_of_interest_gets_its_own_unit_row():
    """For B.z_axis the free pair of the frame is (w, u) and v = w x u: w.w = 1 is a row in
    the variables of interest only (without it w's sphere would not be counted and the
    system would hold everywhere). A universal joint's pointing map is singular where the
    pointed axis lies along the first joint axis: w = ±x."""
    source = """spatial
body b
universal u: ground(0, 0, 0) -- b(0, 0, 0) axes (1, 0, 0), (0, 1, 0)
output b.z_axis
singular wrt outputs
"""
    system = compile_text(source, "uz.mbs")
    assert [system.equations[i].note for i in system.rank.rows_without_multiplier] == \
        ["w.w = 1"]
    notes = [e.note for e in system.equations[:6]]
    assert notes == ["w.w = 1", "u.u = 1", "w.u = 0", "vx = (w x u)x", "vy = (w x u)y",
                     "vz = (w x u)z"]
    assert system.rank.expected_dimension == 1
    num = NumericSystem.from_system(system)
    result = trace(num, 50, 0.05, 0)
    w = result.points[:, [num.index(f"b_w{c}") for c in "xyz"]]
    assert len(w) > 100
    assert np.allclose(np.abs(w[:, 0]), 1, atol=1e-9)
    # Φ holds at the universal joint's configurations, with the frame by forward kinematics
    p = Phi(system)
    rng = np.random.default_rng(0)
    for a, b in rng.uniform(-np.pi, np.pi, (10, 2)):
        values = {**frame("b", rot(X, a) @ rot(Y, b))}
        assert p.residual(values) < 1e-12


def test_a_five_dof_arms_pose_gets_a_hint():
    """A 5R arm asked for its hand's pose (6 freedoms) holds the singularity system
    everywhere: the warning says what to ask instead."""
    source = FIVE_R.replace("output T, tool.x_axis", "output tool")
    system = compile_text(source, "five_r.mbs")
    messages = [w.message for w in system.warnings]
    assert any(m.startswith("12 variables of interest, minus 6 rows without z entry, exceed "
                            "the mobility nq - ne = 5") and
               m.endswith("(the pose of 'tool' has 6 freedoms; for 5 ask for a point and one "
                          "axis of the body that the joints turn: 'output P, tool.x_axis', "
                          "'.y_axis' or '.z_axis')") for m in messages), messages
