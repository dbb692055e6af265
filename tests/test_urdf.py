"""The URDF front end on five real robots (tests/urdf/): mobility, forward kinematics
against an independent numpy implementation and against Pinocchio, the import text
(goldens, fmt, round trip).

The forward-kinematics test is what verifies the frame derivation of mbsl/frontend/urdf.py
(MBSL body frame = URDF link frame times C_L, C_child = (R_L R_o)^T): at random joint
values within the limits, Phi has a solution (found by forward substitution, each equation
of the serial chain defining one variable from earlier ones) whose tip position and frame
agree with the URDF's own semantics, computed here from the XML directly.
"""

from __future__ import annotations

import math
import re
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import sympy

from conftest import IN_CI
from mbsl.driver import compile_file, compile_text
from mbsl.frontend.urdf import import_text
from mbsl.numeric import NumericSystem
from mbsl.passes import Options
from mbsl.targets import TARGETS, TargetOptions, prepare

URDF = Path(__file__).resolve().parent / "urdf"

#: (file, --tip, mobility, the tip link)
ROBOTS = {
    "ur5": ("ur5_joint_limited_robot.urdf", None, 6, "wrist_3_link"),
    "panda_tcp": ("panda.urdf", "panda_hand_tcp", 7, "panda_hand_tcp"),
    "panda_link7": ("panda.urdf", "panda_link7", 7, "panda_link7"),
    "so100": ("so100.urdf", "gripper", 5, "gripper"),
    "kinova": ("kinova.urdf", None, 6, "j2s6s200_link_6"),
    "double_pendulum": ("double_pendulum.urdf", None, 2, "link2"),
}


def pinocchio_or_skip():
    """Pinocchio, else skip the test (fail it in CI, which installs it: .ci/run)."""
    try:
        import pinocchio
    except ImportError:
        if IN_CI:
            pytest.fail("needs Pinocchio: pip install pin (CI is set: .ci/run installs it)")
        pytest.skip("needs Pinocchio: pip install pin")
    return pinocchio


# ------------------------------------------------------------ independent URDF kinematics

def _rpy(r, p, y):
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _rot(axis, q):
    a = np.asarray(axis, float)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(q) * k + (1 - math.cos(q)) * (k @ k)


class Robot:
    """A URDF file read with xml.etree: the joints by child link, FK of the chain."""

    def __init__(self, path: Path):
        self.root = ET.parse(path).getroot()
        self.joints = {}
        for j in self.root.findall("joint"):
            origin = j.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            axis_el = j.find("axis")
            axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None
                                                else "1 0 0").split()])
            if j.get("type") != "fixed":
                axis = axis / np.linalg.norm(axis)
            limit = j.find("limit")
            lim = None
            if limit is not None and limit.get("lower") is not None:
                lim = (float(limit.get("lower")), float(limit.get("upper")))
            mimic = j.find("mimic")
            self.joints[j.find("child").get("link")] = dict(
                name=j.get("name"), type=j.get("type"), parent=j.find("parent").get("link"),
                xyz=np.array(xyz), rpy=rpy, axis=axis, limit=lim,
                mimic=None if mimic is None else (mimic.get("joint"),
                                                  float(mimic.get("multiplier", 1)),
                                                  float(mimic.get("offset", 0))))
        children = {j["parent"] for j in self.joints.values()} | set(self.joints)
        self.root_link = next(n for n in children if n not in self.joints)

    def chain(self, tip: str, base: str):
        out = []
        while tip != base:
            j = self.joints[tip]
            out.append(j)
            tip = j["parent"]
        return out[::-1]

    def fk(self, tip: str, base: str, q: dict):
        """(R, p): the tip link's frame in the base link's frame."""
        R, p = np.eye(3), np.zeros(3)
        for j in self.chain(tip, base):
            p = p + R @ j["xyz"]
            R = R @ _rpy(*j["rpy"])
            v = q.get(j["name"], 0.0)
            if j["type"] in ("revolute", "continuous"):
                R = R @ _rot(j["axis"], v)
            elif j["type"] == "prismatic":
                p = p + R @ (v * j["axis"])
        return R, p

    def sample(self, tip: str, base: str, rng) -> dict:
        q = {}
        for j in self.chain(tip, base):
            if j["type"] == "fixed":
                continue
            lim = j["limit"]
            if j["type"] == "prismatic" or (j["type"] == "revolute" and lim is not None
                                            and 0 < lim[1] - lim[0] < 2 * math.pi):
                q[j["name"]] = rng.uniform(*lim)
            else:
                q[j["name"]] = rng.uniform(-math.pi, math.pi)
        return q


# ------------------------------------------------------------ solving Phi from joint values

class ChainSolver:
    """Phi's variables from joint values: the joints' cosines and sines, then every
    equation that holds a single unknown defines it (linear, or quadratic with one root in
    the variable's range: a limit's slack t^2 = ...)."""

    def __init__(self, system):
        self.system = system
        self.values = {sympy.Symbol(k): sympy.Float(float(v), 30)
                       for k, v in system.constant_values().items()}
        self.eqs = [e for e in system.equations if e.relation == "="]
        self.names = system.variable_names()
        self.ranges = {v.name: (float(v.lo), float(v.hi)) for v in system.variables}
        self.num = NumericSystem.from_system(system)
        self.angles = {a.name: (a.cos, a.sin) for a in system.angles}
        # the order of definition, found once symbolically
        known = {n for a in self.angles.values() for n in a}
        self.order = []
        pending = list(range(len(self.eqs)))
        while pending:
            progress = False
            for i in list(pending):
                expr = self.eqs[i].expr.xreplace(self.values)
                unknown = {s.name for s in expr.free_symbols} - known
                if len(unknown) == 1:
                    x = unknown.pop()
                    poly = sympy.Poly(sympy.expand(expr), sympy.Symbol(x))
                    f = sympy.lambdify([sympy.Symbol(n) for n in self.names],
                                       [c for c in poly.all_coeffs()])
                    self.order.append((x, f))
                    known.add(x)
                    pending.remove(i)
                    progress = True
                elif not unknown:
                    pending.remove(i)
            assert progress, f"no equation defines one of {sorted(set(self.names) - known)}"
        assert known == set(self.names)

    def solve(self, joints: dict, name_of: dict) -> np.ndarray:
        x = dict.fromkeys(self.names, 0.0)
        mech = self.system.mechanism
        angles = {}
        for joint, value in joints.items():
            if mech.quantities[name_of[joint]].kind == "angle":
                angles[name_of[joint]] = value
            else:  # a prismatic joint's distance
                x[name_of[joint]] = value
        # a joint's angle is its own variable, or (parallel axes) a difference of its
        # bodies' angles about the common axis
        for name, value in mech.angles_at(angles).items():
            c, s = self.angles[name]
            x[c], x[s] = math.cos(value), math.sin(value)
        for var, f in self.order:
            coeffs = [complex(c) for c in f(*[x[n] for n in self.names])]
            roots = np.roots(coeffs)
            lo, hi = self.ranges[var]
            real = [r.real for r in roots if abs(r.imag) < 1e-7 and lo - 1e-9 <= r.real <= hi + 1e-9]
            assert len(real) == 1, (var, roots, (lo, hi))
            x[var] = real[0]
        vec = np.array([x[n] for n in self.names])
        residual = self.num.residual(vec)
        assert residual <= 1e-9, f"Phi's residual {residual:.2e} at the chain's solution"
        return vec


_CACHE: dict = {}


def compiled(key: str):
    if key not in _CACHE:
        file, tip, _, _ = ROBOTS[key]
        path = URDF / file
        t0 = time.perf_counter()
        system = compile_file(str(path), Options(wrt=("none",)), tip=tip)
        seconds = time.perf_counter() - t0
        imported = import_text(path.read_text(encoding="utf-8"), str(path), None, tip)
        _CACHE[key] = (system, imported, ChainSolver(system), seconds)
    return _CACHE[key]


def _tip_frame(system, imported, tip_link: str, vec: np.ndarray):
    """The tip's URDF frame from the MBSL solution: (R, p), R = M_body · C_tip^T."""
    names = system.variable_names()
    value = dict(zip(names, vec))
    subs = {sympy.Symbol(k): float(v) for k, v in system.constant_values().items()}
    subs.update({sympy.Symbol(k): v for k, v in value.items()})
    # the tip's body: the chain's last moving link, the last body declared
    body = [ln.split()[1] for ln in imported.text.splitlines() if ln.startswith("body ")][-1]
    quantities = system.mechanism.quantities
    point = tip_link if f"{tip_link}.x" in quantities and tip_link != body else body
    p = np.array([float(quantities[f"{point}.{x}"].expr.xreplace(subs)) for x in "xyz"])
    # the body's frame [u v w]: its variables, or expressions in the joints' angles
    M = np.array(quantities[f"{body}.orientation"].expr.xreplace(subs), dtype=float)
    # C of the tip: the body's comment (identity when absent); a fixed tip frame's own
    line = next(ln for ln in imported.text.splitlines()
                if ln.startswith(f"body {body} ") or ln == f"body {body}")
    m = re.search(r"C = (\[\[.*?\]\])", line)
    C = np.array(eval(m.group(1))) if m else np.eye(3)
    R = M @ C.T
    if point != body:
        m = re.search(r"its frame = body frame \* (\[\[.*?\]\])", next(
            ln for ln in imported.text.splitlines() if ln.startswith(f"point {point} ")))
        R = M @ (np.array(eval(m.group(1))) if m else np.eye(3))
    return R, p


def _name_map(imported) -> dict:
    """URDF joint name -> MBSL joint name, from the import text's comments."""
    out = {}
    for line in imported.text.splitlines():
        m = re.match(r"(revolute|prismatic) (\w+):.*# <joint name=\"([^\"]+)\"", line)
        if m:
            out[m.group(3)] = m.group(2)
    return out


# ------------------------------------------------------------ tests

@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_mobility(key, mbslc):
    file, tip, mobility, _ = ROBOTS[key]
    t0 = time.perf_counter()
    code, out, err = mbslc("check", str(URDF / file), *(("--tip", tip) if tip else ()))
    seconds = time.perf_counter() - t0
    print(f"{key}: mbslc check {seconds:.2f} s (import, compile, numerical check)")
    assert code == 0, err
    assert "(no redundant equation)" in out, out
    count = re.search(r"mobility \(Gruebler-Kutzbach\): .*= (-?\d+)$", out, re.M)
    numerical = re.search(r"mobility \(numerical\): (\d+) \(nq - rank dPhi_q", out)
    assert count and numerical, out
    assert int(count.group(1)) == mobility
    assert int(numerical.group(1)) == mobility
    assert "Traceback" not in err


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_forward_kinematics_numpy(key):
    """Phi's solution at 10 random joint values: the tip's position and URDF frame agree
    with an independent FK of the XML to 1e-9."""
    file, tip, _, tip_link = ROBOTS[key]
    system, imported, solver, seconds = compiled(key)
    print(f"{key}: import + compile (wrt none) {seconds:.2f} s")
    robot = Robot(URDF / file)
    names = _name_map(imported)
    rng = np.random.default_rng(14)
    for _ in range(10):
        q = robot.sample(tip_link, robot.root_link, rng)
        vec = solver.solve(q, names)
        R, p = _tip_frame(system, imported, tip_link, vec)
        R0, p0 = robot.fk(tip_link, robot.root_link, q)
        assert np.max(np.abs(p - p0)) <= 1e-9, (q, p, p0)
        assert np.max(np.abs(R - R0)) <= 1e-9, (q, R, R0)


def test_frames_coincide_at_zero():
    """At zero joint values every MBSL frame is the base's, so C_L is the URDF link's
    orientation at zero, transposed (what the body comments give)."""
    robot = Robot(URDF / "panda.urdf")
    _, imported, _, _ = compiled("panda_tcp")
    with_c = []
    for line in imported.text.splitlines():
        m = re.match(r"body (\w+)  # <link name=\"(\w+)\"[^;]*(?:; C = (\[\[.*?\]\]))?$", line)
        if m:
            R0, _ = robot.fk(m.group(2), robot.root_link, {})
            C = np.array(eval(m.group(3))) if m.group(3) else np.eye(3)
            assert np.allclose(C, R0.T, atol=1e-15), line
            if m.group(3):
                with_c.append(m.group(1))
    # link1 and link3 (-pi/2 then +pi/2 about x) have C = I
    assert with_c == ["panda_link2", "panda_link4", "panda_link6", "panda_link7"]


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_forward_kinematics_pinocchio(key):
    """The same against Pinocchio's forward kinematics (frames oMf of the base and tip)."""
    pin = pinocchio_or_skip()
    file, tip, _, tip_link = ROBOTS[key]
    system, imported, solver, _ = compiled(key)
    robot = Robot(URDF / file)
    model = pin.buildModelFromUrdf(str(URDF / file))
    data = model.createData()
    names = _name_map(imported)
    rng = np.random.default_rng(41)
    body = pin.FrameType.BODY  # a link is a BODY frame (a joint of the same name is not)
    base_id, tip_id = model.getFrameId(robot.root_link, body), model.getFrameId(tip_link, body)
    assert tip_id < model.nframes
    for _ in range(10):
        q = robot.sample(tip_link, robot.root_link, rng)
        config = pin.neutral(model)
        for joint, value in q.items():
            jm = model.joints[model.getJointId(joint)]
            if jm.nq == 2:  # a continuous joint: cos, sin in q
                config[jm.idx_q], config[jm.idx_q + 1] = math.cos(value), math.sin(value)
            else:
                config[jm.idx_q] = value
        pin.forwardKinematics(model, data, config)
        pin.updateFramePlacements(model, data)
        rel = data.oMf[base_id].inverse() * data.oMf[tip_id]
        vec = solver.solve(q, names)
        R, p = _tip_frame(system, imported, tip_link, vec)
        assert np.max(np.abs(p - rel.translation)) <= 1e-9, (q, p, rel.translation)
        assert np.max(np.abs(R - rel.rotation)) <= 1e-9, (q, R, rel.rotation)


def test_limits_and_unlimited_joints():
    """Panda: its seven limits as written; Kinova: continuous joints and a range of 2π or
    more unlimited, the others' limits kept (wider than π); UR5: ±π is a full turn."""
    panda = compiled("panda_tcp")[1].text
    assert "limit panda_joint4 in [-3.0718, -0.0698]" in panda
    assert len(re.findall(r"^limit ", panda, re.M)) == 7
    kinova = compiled("kinova")[1].text
    assert "limit j2s6s200_joint_2 in [0.820304748437, 5.46288055874]" in kinova
    assert not re.search(r"^limit j2s6s200_joint_[146] ", kinova, re.M)
    ur5 = compiled("ur5")
    assert not re.search(r"^limit ", ur5[1].text, re.M)
    assert any("2π or more" in n.message for n in ur5[1].notes)


@pytest.mark.parametrize("key,name", [("double_pendulum", "double_pendulum.mbs"),
                                      ("ur5", "ur5_joint_limited_robot.mbs")])
def test_import_golden(key, name, golden):
    golden(f"urdf/{name}", compiled(key)[1].text)


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_import_is_formatted(key):
    from mbsl.editor.fmt import format_text
    text = compiled(key)[1].text
    assert format_text(text, "imported.mbs") == text


@pytest.mark.parametrize("key", ["ur5", "panda_tcp", "double_pendulum"])
def test_round_trip(key, tmp_path, mbslc):
    """mbslc import writes a .mbs that compiles to the same cuik text as the .urdf."""
    file, tip, _, _ = ROBOTS[key]
    out = tmp_path / "robot.mbs"
    code, _, err = mbslc("import", str(URDF / file), "-o", str(out),
                         *(("--tip", tip) if tip else ()))
    assert code == 0, err
    target = TARGETS["cuik"]
    opts = TargetOptions(source_name="robot")
    via_urdf = compile_file(str(URDF / file), tip=tip)
    via_mbs = compile_file(str(out))
    a = target.render(prepare(via_urdf, target), opts)
    b = target.render(prepare(via_mbs, target), opts)
    assert a == b
    assert "[SYSTEM EQS]" in a and "xi" in a  # the rank conditions are there
    again = compile_file(str(URDF / file), tip=tip)
    assert target.render(prepare(again, target), opts) == a  # byte-identical across runs


def test_import_stdout_and_notes(mbslc):
    code, out, err = mbslc("import", str(URDF / "so100.urdf"))
    assert code == 0
    assert out.startswith("# Imported by mbslc from so100.urdf (robot 'so_arm100')")
    # the joint 'gripper' and the link 'gripper' would clash: one note lists the rename
    assert "revolute gripper_joint: gripper(" in out
    assert err.count("renamed to valid MBSL names") == 1
    assert "'gripper' -> 'gripper_joint'" in err


def test_fixed_tip_is_a_point():
    text = compiled("panda_tcp")[1].text
    point = next(ln for ln in text.splitlines() if ln.startswith("point panda_hand_tcp = "))
    assert point.startswith("point panda_hand_tcp = panda_link7(0, 0, -0.2104)")
    # the pose of the tip: the tip frame's position, its body's orientation
    assert "output panda_hand_tcp, panda_link7.orientation  #" in text


def test_names_made_valid():
    text = """<robot name="r-1"><link name="base"/><link name="a-b"/><link name="point"/>
<joint name="2j" type="continuous"><parent link="base"/><child link="a-b"/></joint>
<joint name="j.3" type="continuous"><parent link="a-b"/><child link="point"/>
<origin xyz="1 0 0"/></joint></robot>"""
    imported = import_text(text, "r.urdf")
    assert "body a_b  #" in imported.text and "body point_  #" in imported.text
    assert "revolute joint_2j: ground(0, 0, 0) -- a_b(0, 0, 0) axis (1, 0, 0)" in imported.text
    assert "revolute j_3: a_b(1, 0, 0) -- point_(0, 0, 0)" in imported.text
    notes = [n.message for n in imported.notes if "renamed" in n.message]
    assert notes == ["renamed to valid MBSL names: 'a-b' -> 'a_b', 'point' -> 'point_', "
                     "'2j' -> 'joint_2j', 'j.3' -> 'j_3'"]
    compile_text(imported.text, "r.mbs")  # it compiles


def test_prismatic_mimic_on_the_chain():
    """A prismatic joint mimicking another on the chain: one eq between the distances; the
    chain keeps one freedom less."""
    text = """<robot name="slides"><link name="base"/><link name="a"/><link name="b"/>
<joint name="s1" type="prismatic"><parent link="base"/><child link="a"/><axis xyz="1 0 0"/>
<limit lower="0" upper="1"/></joint>
<joint name="s2" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
<limit lower="-1" upper="2"/><mimic joint="s1" multiplier="2" offset="-0.5"/></joint>
<link name="c"/><joint name="r" type="continuous"><parent link="b"/><child link="c"/>
<origin xyz="0 0 1"/></joint></robot>"""
    imported = import_text(text, "slides.urdf")
    assert "eq s2 = 2*s1 - 0.5  # <mimic> line 5; joint 's2' mimics 's1'" in imported.text
    system = compile_text(imported.text, "slides.mbs", Options(wrt=("none",)))
    from mbsl.numeric import assembled_configurations, numeric_rank
    num, found = assembled_configurations(system, count=3)
    assert found
    for x in found:
        assert abs(x[num.index("s2")] - (2 * x[num.index("s1")] - 0.5)) < 1e-9
        assert num.n - numeric_rank(num.J(x)) == 2  # s1 and r
