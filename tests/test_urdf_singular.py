"""Real robots' singularities from their URDF files, against Pinocchio as the oracle.

Pinocchio reads the same URDF and computes the tip's 6xN frame Jacobian; nothing of the
compiler is used to compute it. Checked:

- UR5 with four joints fixed by sections: every traced point is singular for Pinocchio
  (relative sigma_min of its 6x6 Jacobian below 1e-6), and every sign change of det J on
  a grid over the two free joints is near a traced point: the wrist (sin q5 = 0), elbow
  (sin q3 = 0) and shoulder curves, both ways;
- generic configurations are not singular for either;
- Panda (7 joints with real limits, tip panda_link7) with four joints fixed: every traced
  point is either singular for Pinocchio (rank of the 6x7 Jacobian below 6, the
  singularities of the map to SE(3)) or has a joint at a limit, and trace says which.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path

import numpy as np
import pytest

from conftest import IN_CI
from mbsl.driver import compile_text
from mbsl.frontend.urdf import import_text
from mbsl.numeric import NumericSystem
from mbsl.trace import limit_causes, named_column, system_angles, trace

URDF = Path(__file__).resolve().parent / "urdf"


def pinocchio():
    try:
        import pinocchio as pin
    except ImportError:
        if IN_CI:
            pytest.fail("needs Pinocchio (pip install pin), and CI is set: it must run")
        pytest.skip("needs Pinocchio: pip install pin")
    return pin


def relative_smin(m: np.ndarray) -> float:
    s = np.linalg.svd(m, compute_uv=False)
    return float(s[-1] / s[0])


class Oracle:
    """Pinocchio's frame Jacobian of a link, as a function of joint values by name."""

    def __init__(self, path: Path, tip: str):
        pin = pinocchio()
        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(path))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(tip, pin.FrameType.BODY)  # the link (a joint may
        # share its name, as the SO-100's gripper)

    def placement(self, joints: dict):
        """The link's URDF frame (R, p) at these joint values."""
        self.jacobian(joints)
        m = self.data.oMf[self.frame]
        return np.asarray(m.rotation), np.asarray(m.translation)

    def jacobian(self, joints: dict) -> np.ndarray:
        """The 6xN frame Jacobian [v; w] (world-aligned, at the link's origin): one column
        per joint of the dict."""
        pin, model = self.pin, self.model
        q = pin.neutral(model)
        for name, value in joints.items():
            j = model.joints[model.getJointId(name)]
            if j.nq == 2:  # continuous: cos, sin
                q[j.idx_q:j.idx_q + 2] = (np.cos(value), np.sin(value))
            else:
                q[j.idx_q] = value
        pin.framesForwardKinematics(model, self.data, q)
        jac = pin.computeFrameJacobian(model, self.data, q, self.frame,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        # the columns of the given joints, in their order (a gripper's jaw has its own)
        cols = [model.joints[model.getJointId(name)].idx_v for name in joints]
        return np.asarray(jac)[:, cols]


def traced(path: Path, section: str, tip=None):
    imported = import_text(path.read_text(), path.name, tip=tip)
    system = compile_text(imported.text + f"section {section}\n", path.stem + ".mbs")
    num = numeric(system)
    return system, num, trace(num, 200, 0.05, 0)


def gap(a: float, b: float) -> float:
    """|a - b| for angles, modulo 2 pi (atan2 gives (-pi, pi]; a limit may exceed pi)."""
    return abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def numeric(system) -> NumericSystem:
    """The system's NumericSystem, with its angles by name (system_angles: a joint after a
    parallel one is a difference of two bodies' angles)."""
    num = NumericSystem.from_system(system)
    num.joint_angles = system_angles(system)
    return num


def joint_values(num, x, joints) -> dict:
    return {j: float(named_column(num.names, np.asarray(x)[None, :], j, num.joint_angles)[0])
            for j in joints}


# ------------------------------------------------------------------------ UR5
UR5 = URDF / "ur5_joint_limited_robot.urdf"
UR5_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")
UR5_FIXED = {"shoulder_pan_joint": 0.3, "shoulder_lift_joint": -1.0, "wrist_1_joint": 0.5,
             "wrist_3_joint": 0.2}
UR5_SECTION = ", ".join(f"{k} = {v}" for k, v in UR5_FIXED.items())


@pytest.fixture(scope="module")
def ur5():
    oracle = Oracle(UR5, "wrist_3_link")
    system, num, result = traced(UR5, UR5_SECTION)
    return oracle, num, result


def test_ur5_traced_points_are_singular_for_pinocchio(ur5):
    oracle, num, result = ur5
    pts = result.points
    assert len(pts) > 500
    for x in pts[:: max(1, len(pts) // 400)]:
        q = joint_values(num, x, UR5_JOINTS)
        for k, v in UR5_FIXED.items():
            assert abs(q[k] - v) < 1e-8
        assert relative_smin(oracle.jacobian(q)) < 1e-6, q


def test_ur5_every_sign_change_of_det_j_is_traced(ur5):
    """det J over a grid of (elbow, wrist 2): each sign change between two neighbours is
    a crossing of the singular set, and must be near a traced point."""
    oracle, num, result = ur5
    free = np.array([list(joint_values(num, x, ("elbow_joint", "wrist_2_joint")).values())
                     for x in result.points])
    grid = np.linspace(-np.pi + 0.02, np.pi - 0.02, 41)
    det = np.array([[np.linalg.det(oracle.jacobian({**UR5_FIXED, "elbow_joint": a,
                                                    "wrist_2_joint": b}))
                     for b in grid] for a in grid])
    step = grid[1] - grid[0]

    def near(a, b):
        d = np.abs(free - [a, b])
        d = np.minimum(d, 2 * np.pi - d)
        return np.min(np.max(d, axis=1)) < 1.5 * step

    changes = 0
    for i in range(len(grid)):
        for k in range(len(grid)):
            for di, dk in ((1, 0), (0, 1)):
                if i + di < len(grid) and k + dk < len(grid) and \
                        det[i, k] * det[i + di, k + dk] < 0:
                    changes += 1
                    a = 0.5 * (grid[i] + grid[i + di])
                    b = 0.5 * (grid[k] + grid[k + dk])
                    assert near(a, b), (a, b)
    # the wrist line j5 = 0, the elbow line j3 = 0 and the two shoulder lines cross the
    # grid's inside (j5 = pi and j3 = pi lie on its edge, where the angles wrap)
    assert changes >= 4 * 30


def test_ur5_generic_configurations_are_regular_for_both():
    oracle = Oracle(UR5, "wrist_3_link")
    imported = import_text(UR5.read_text(), UR5.name)
    system = compile_text(imported.text, "ur5.mbs")
    rng = np.random.default_rng(4)
    regular = 0
    for q in rng.uniform(-np.pi, np.pi, (20, 6)):
        s = relative_smin(oracle.jacobian(dict(zip(UR5_JOINTS, q))))
        regular += s > 1e-3  # (metres and radians mixed: sigma_min/sigma_max is small)
    assert regular >= 15
    assert system.rank.expected_dimension == 5


# ---------------------------------------------------------------------- Panda
PANDA = URDF / "panda.urdf"
PANDA_JOINTS = tuple(f"panda_joint{k}" for k in range(1, 8))


@pytest.fixture(scope="module")
def panda():
    oracle = Oracle(PANDA, "panda_link7")
    # four of seven fixed: the map to SE(3) is singular on a set of dimension 5 (the 6x7
    # Jacobian loses rank in codimension 2 of C, and a joint at a limit leaves a 6x6 one
    # singular in codimension 1 of its face), so the section is curves
    fixed = {"panda_joint1": 0.2, "panda_joint3": -0.4, "panda_joint5": 0.1,
             "panda_joint7": 0.5}
    system, num, result = traced(PANDA, ", ".join(f"{k} = {v}" for k, v in fixed.items()),
                                 tip="panda_link7")
    return oracle, system, num, result


def test_panda_traced_set_is_singular_or_at_a_limit(panda):
    oracle, system, num, result = panda
    assert len(result.points) > 100
    causes = limit_causes(system, num, result)
    limits = {lim.subject: (float(lim.lo), float(lim.hi))
              for lim in system.limits}
    singular_pieces = limit_pieces = 0
    for piece, cause in zip(result.pieces, causes):
        for x in piece[:: max(1, len(piece) // 20)]:
            q = joint_values(num, x, PANDA_JOINTS)
            at_limit = any(min(gap(q[j], lo), gap(q[j], hi)) < 1e-6
                           for j, (lo, hi) in limits.items())
            singular = relative_smin(oracle.jacobian(q)) < 1e-6
            assert singular or at_limit, q
        if cause:  # trace names limits: the joints named are at them
            limit_pieces += 1
            for joint, end in cause:
                lo, hi = limits[joint]
                q = joint_values(num, piece[len(piece) // 2], PANDA_JOINTS)
                assert gap(q[joint], hi if end == "upper" else lo) < 1e-6
        elif cause == []:
            singular_pieces += 1
            q = joint_values(num, piece[len(piece) // 2], PANDA_JOINTS)
            assert relative_smin(oracle.jacobian(q)) < 1e-6
    assert limit_pieces >= 1


# ------------------------------------------------------- fewer than 6 freedoms
SO100 = URDF / "so100.urdf"
SO100_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")


def test_so100_outputs_are_the_tip_position_and_an_axis_it_turns():
    """A 5-DOF arm: its pose has 6 freedoms, so the importer takes the tip's position and
    one frame axis (R^3 x S^2, 5 freedoms); traced points of a section are where the 6x5
    Jacobian of (position, axis) loses rank, from Pinocchio's v and w: [v; w x a], or a
    joint at its limit."""
    imported = import_text(SO100.read_text(), SO100.name, tip="gripper")
    assert "output gripper.x, gripper.y, gripper.z, gripper.x_axis  #" in imported.text
    fixed = {"shoulder_pan": 0.2, "elbow_flex": -1.0, "wrist_roll": 0.3}
    system = compile_text(imported.text + "section " + ", ".join(
        f"{k} = {v}" for k, v in fixed.items()) + "\n", "so100.mbs")
    assert system.expected_dimension == 1
    num = numeric(system)
    result = trace(num, 200, 0.05, 0)
    assert len(result.points) > 50
    oracle = Oracle(SO100, "gripper")
    limits = {lim.subject: (float(lim.lo), float(lim.hi))
              for lim in system.limits}
    singular_points = 0
    for x in result.points[:: max(1, len(result.points) // 200)]:
        q = joint_values(num, x, SO100_JOINTS)
        jac = oracle.jacobian(q)
        a = np.array([x[num.index(f"gripper_u{c}")] for c in "xyz"])
        m = np.vstack([jac[:3], np.cross(jac[3:].T, a).T])
        at_limit = any(min(gap(q[j], lo), gap(q[j], hi)) < 1e-6
                       for j, (lo, hi) in limits.items())
        singular = relative_smin(m) < 1e-6
        assert singular or at_limit, q
        singular_points += singular
    assert singular_points > 10
    rng = np.random.default_rng(0)
    regular = 0
    for q in rng.uniform(-1.5, 1.5, (20, 5)):
        jac = oracle.jacobian(dict(zip(SO100_JOINTS, q)))
        r, _ = oracle.placement(dict(zip(SO100_JOINTS, q)))
        line = next(ln for ln in imported.text.splitlines() if ln.startswith("body gripper"))
        c = np.array(eval(line.split("C = ")[1])) if "C = " in line else np.eye(3)
        a = (r @ c)[:, 0]  # the MBSL x axis of the gripper's body, in the world
        m = np.vstack([jac[:3], np.cross(jac[3:].T, a).T])
        regular += relative_smin(m) > 1e-3
    assert regular >= 15  # the outputs are generically a local chart: not all singular


DOUBLE = URDF / "double_pendulum.urdf"


def test_double_pendulum_outputs_its_tip_in_the_plane_of_motion():
    """A planar 2R in space: two coordinates of a point the chain moves (the last link's
    centre of mass: its origin sits on the second joint), singular where the 2x2 Jacobian
    of that point, from Pinocchio, is."""
    imported = import_text(DOUBLE.read_text(), DOUBLE.name)
    assert "output link2_com.y, link2_com.z  #" in imported.text
    system = compile_text(imported.text, "double_pendulum.mbs")
    assert system.expected_dimension == 1
    num = numeric(system)
    result = trace(num, 200, 0.05, 0)
    assert len(result.points) > 50
    oracle = Oracle(DOUBLE, "link2")
    com = np.array([-0.0050107, 1.9371e-10, 0.10088])
    for x in result.points[:: max(1, len(result.points) // 100)]:
        q = joint_values(num, x, ("joint1", "joint2"))
        jac = oracle.jacobian(q)
        r, p = oracle.placement(q)
        v = jac[:3] + np.cross(jac[3:].T, r @ com).T  # the centre of mass's velocity
        assert abs(np.linalg.det(v[1:3])) < 1e-9 * max(1.0, np.abs(v).max() ** 2), q
        assert np.allclose([x[num.index("link2_com_y")], x[num.index("link2_com_z")]],
                           (p + r @ com)[1:3], atol=1e-9)
