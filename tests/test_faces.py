"""--faces (passes/faces.py): one system per set of joint limits at a bound.

The union of the face systems' solution sets is the singularity set of the
whole system, projected on the configuration variables. Checked numerically
both ways: every traced point of a face system, completed with the whole
system's slacks and a null vector of its dPhi_z^T, solves the whole system;
every traced point of the whole system, completed the same way, solves the
face system of the limits it has at a bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from mbsl.driver import compile_file
from mbsl.errors import MbslError
from mbsl.numeric import NumericSystem
from mbsl.passes import Options
from mbsl.trace import trace

from conftest import EXAMPLES, ROOT, RPS_FREE_TILT, compile_variant


def _limit_values(whole, values: dict) -> dict:
    """The slack variables of the whole system's limits at a configuration."""
    out = {}
    consts = {s: float(v) for s, v in whole.constant_values().items()}
    for lim in whole.limits:
        if lim.kind == "distance":
            m = float((lim.lo + lim.hi) / 2)
            h = float((lim.hi - lim.lo) / 2)
            s = min(1.0, max(-1.0, (values[lim.variable] - m) / h))
            out[lim.sin_name] = s
            out[lim.cos_name] = math.sqrt(max(0.0, 1 - s * s))
        else:
            definition = next(e for e in whole.equations
                              if e.kind == "limit_def" and e.origin == lim.origin)
            cr = sympy.Symbol(lim.cos_name)
            poly = cr - definition.expr  # the definition is cr - cos(theta - mu) = 0
            env = dict(consts)
            env.update({sympy.Symbol(k): v for k, v in values.items()})
            value = float(poly.xreplace(env))
            out[lim.cos_name] = value
            alpha = float((lim.hi - lim.lo) / 2)
            out[lim.sin_name] = math.sqrt(max(0.0, value - math.cos(alpha)))
    return out


def _completed_residual(system, values: dict) -> float:
    """The largest residual of system at values completed with its multipliers: a unit
    null vector of dPhi_z^T (the rows that have a multiplier), xi1 >= 0."""
    known = {k: v for k, v in values.items() if k in system.variable_names()}
    rank = system.rank
    xi_names = [n for n, _ in rank.multipliers] if rank is not None else []
    others = [n for n in system.variable_names() if n not in xi_names]
    missing = [n for n in others if n not in known]
    assert not missing, missing
    if xi_names:
        rows = [row for _, row in rank.multipliers]
        phi = NumericSystem.from_system(system, equations=rows, variables=others)
        x = np.array([known[n] for n in others])
        cols = [others.index(n) for n in rank.z if n in others]
        m = phi.J(x)[:, cols]
        u, _, _ = np.linalg.svd(m)
        xi = u[:, -1] if m.shape[0] <= m.shape[1] else u[:, m.shape[1]]
        if xi[0] < 0:
            xi = -xi
        known.update(dict(zip(xi_names, xi)))
    whole = NumericSystem.from_system(system)
    point = np.array([known[n] for n in whole.names])
    inside = np.all(point >= whole.lo - 1e-9) and np.all(point <= whole.hi + 1e-9)
    return float(np.abs(whole.F(point)).max()) if inside else math.inf


def _points(system, seeds=200):
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=seeds, step=0.1, seed=0)
    pts = [row for piece in result.pieces for row in piece]
    return num.names, (pts if len(pts) < 50 else pts[::7])


def _tags(face) -> set:
    return {tag for tag, _ in face.face}


def _face_of(faces, at: set):
    """The face system whose set holds a point with the limits `at` at a bound."""
    for f in faces:
        if _tags(f) == at:
            return f
    # left out: inside a face whose every configuration is singular
    return next(f for f in faces if f.rank is None and _tags(f) < at)


def _at_bound(whole, values: dict) -> set:
    """LABEL_lo / LABEL_hi for a distance limit at a bound, LABEL for an angle limit."""
    out = set()
    for lim in whole.limits:
        if lim.kind == "distance" and abs(values[lim.cos_name]) < 1e-6:
            out.add(f"{lim.label}_{'lo' if values[lim.sin_name] < 0 else 'hi'}")
        elif lim.kind == "angle" and abs(values[lim.sin_name]) < 1e-6:
            out.add(lim.label)
    return out


#: example -> traced points expected at least (the slider-crank's set is 2 points)
CASES = {"three_rps": 20, "three_r": 20, "slider_crank_joints": 2}


def _example(name: str, **options):
    """The example; the 3-RPS without its tilt bound, where the strokes reach their limits
    (conftest.RPS_FREE_TILT)."""
    if name == "three_rps":
        return compile_variant(name, *RPS_FREE_TILT, **options)
    return compile_file(str(EXAMPLES / f"{name}.mbs"), Options(**options))


@pytest.fixture(scope="module", params=sorted(CASES))
def family(request):
    return _example(request.param, faces=True), CASES[request.param]


def test_face_points_solve_the_whole_system(family):
    whole, least = family
    checked = 0
    for face in whole.faces:
        names, points = _points(face, seeds=60)
        for x in points:
            values = dict(zip(names, x))
            values.update(_limit_values(whole, values))
            assert _completed_residual(whole, values) < 1e-7, (face.name, values)
            checked += 1
    assert checked >= least


def test_whole_points_solve_their_face_system(family):
    whole, least = family
    names, points = _points(whole)
    assert len(points) >= least
    used = set()
    for x in points:
        values = dict(zip(names, x))
        face = _face_of(whole.faces, _at_bound(whole, values))
        used.add(face.name)
        assert _completed_residual(face, values) < 1e-7, (face.name, values)
    assert len(used) >= 2  # the interior and at least one face


def test_the_faces_of_the_3rps():
    whole = _example("three_rps", faces=True)
    # the strokes are of interest: a stroke at a bound makes its whole face singular,
    # and the faces with two strokes at a bound lie in those of one
    assert [(f.name, f.face, f.rank is not None) for f in whole.faces] == [
        ("three_rps_interior", (), True),
        ("three_rps_at_p1_lo", (("p1_lo", "p1 = 0.5"),), False),
        ("three_rps_at_p1_hi", (("p1_hi", "p1 = 2"),), False),
        ("three_rps_at_p2_lo", (("p2_lo", "p2 = 0.5"),), False),
        ("three_rps_at_p2_hi", (("p2_hi", "p2 = 2"),), False),
        ("three_rps_at_p3_lo", (("p3_lo", "p3 = 0.5"),), False),
        ("three_rps_at_p3_hi", (("p3_hi", "p3 = 2"),), False)]
    interior = whole.faces[0]
    assert (interior.n_equations, interior.n_variables) == (20, 21)
    assert {v.name for v in interior.variables} & {"c_p1", "s_p1"} == set()
    assert (interior.variable("p1").lo, interior.variable("p1").hi) == (
        sympy.Rational(1, 2), 2)
    face_rows = [next(e.expr for e in f.equations if e.kind == "limit_face")
                 for f in whole.faces[1:3]]
    p1 = sympy.Symbol("p1")
    assert face_rows == [p1 - sympy.Rational(1, 2), p1 - 2]
    # the whole system is the one compiled without --faces
    assert whole.equations == _example("three_rps").equations


def test_angle_limits_keep_their_range_off_the_face():
    whole = compile_file(str(EXAMPLES / "three_r.mbs"), Options(faces=True))
    assert len(whole.faces) == 8  # every set of the three limits: all in z
    at1 = next(f for f in whole.faces if _tags(f) == {"lim1"})
    assert at1.face == (("lim1", "g1 = -pi/3 or pi/3"),)
    kinds = [e.kind for e in at1.equations]
    # the other two limits' cr = cos(...) and cr = t^2 + cos(alpha) come after the rank
    # conditions, like sections: never differentiated
    assert kinds.count("limit_range") == 4 and kinds.count("limit_face") == 1
    assert kinds.index("limit_range") > kinds.index("norm")
    assert {n for n, _ in at1.rank.multipliers}.isdisjoint({"cr2", "t2", "cr3", "t3"})


def test_no_limits_is_an_error():
    with pytest.raises(MbslError, match="no joint limits|has none"):
        compile_file(str(EXAMPLES / "four_bar.mbs"), Options(faces=True))


def test_a_distance_off_its_bounds_keeps_the_limit_as_its_range():
    from mbsl.driver import compile_text
    text = ("mechanism slide\nvar x in [-3, 3], l in [0, 5]\nangle a as (c, s)\n"
            "eq x = l*c\nlimit l in [1, 2]\noutput x\nsingular wrt outputs\n")
    whole = compile_text(text, "slide.mbs", Options(faces=True))
    interior, at_lo, at_hi = whole.faces
    # without the slack equations l = 1.5 + 0.5*s, only the range keeps l in [1, 2]
    assert (interior.variable("l").lo, interior.variable("l").hi) == (1, 2)
    assert (at_hi.name, at_hi.face) == ("slide_at_l_hi", (("l_hi", "l = 2"),))
    assert (at_lo.variable("l").lo, at_lo.variable("l").hi) == (0, 5)


# ------------------------------------------------------------------ the command line
def test_faces_writes_one_cuik_file_per_face(mbslc, tmp_path):
    out = tmp_path / "faces"
    code, stdout, stderr = mbslc(str(EXAMPLES / "three_rps.mbs"), "--faces", "-o", str(out),
                                 "--param", "--sigma", "0.1")
    assert code == 0, stderr
    names = ["interior", "at_p1_lo", "at_p1_hi", "at_p2_lo", "at_p2_hi", "at_p3_lo",
             "at_p3_hi"]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"three_rps_{n}.{ext}" for n in names for ext in ("cuik", "param"))
    lines = stdout.splitlines()
    assert lines[0] == (f"{out}/three_rps_interior.cuik: limits at a bound: none; 24 equations "
                        "in 25 variables; expected dimension 1")
    assert lines[2] == (f"{out}/three_rps_at_p1_hi.cuik: limits at a bound: p1 = 2; 13 "
                        "equations in 14 variables; every configuration singular")
    text = (out / "three_rps_at_p1_hi.cuik").read_text()
    assert text.splitlines()[2:4] == [
        "% One face of the joint limits (mbslc --faces): limits at a bound: p1 = 2; with the "
        "other faces' systems, the singularity set.",
        "% No rank conditions: a limit at a bound here is of interest, so every configuration "
        "of this face is singular."]
    assert "p1 - 2 = 0;" in text and "xi1" not in text
    assert "SIGMA = 0.1" in (out / "three_rps_at_p1_hi.param").read_text()
    # the same bytes again
    again = tmp_path / "again"
    mbslc(str(EXAMPLES / "three_rps.mbs"), "--faces", "-o", str(again), "--param",
          "--sigma", "0.1")
    assert all((again / p.name).read_bytes() == p.read_bytes() for p in out.iterdir())


@pytest.mark.parametrize("argv, message", [
    (["--faces"], "--faces writes one file per face: -o names the folder for them"),
    (["--faces", "-t", "latex", "-o", "{tmp}/f"], "it needs --target cuik, not --target latex"),
    (["--faces", "-o", "{tmp}/no/such/f"], "the folder {tmp}/no/such does not exist"),
    (["--faces", "-o", "{tmp}/file"], "('{tmp}/file' is a file)"),
])
def test_faces_usage_errors(mbslc, tmp_path, argv, message):
    (tmp_path / "file").write_text("x")
    argv = [a.format(tmp=tmp_path) for a in argv]
    code, stdout, stderr = mbslc(str(EXAMPLES / "three_r.mbs"), *argv)
    assert code == 1 and stdout == ""
    assert message.format(tmp=tmp_path) in stderr and "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_faces_of_a_system_without_limits_is_an_error(mbslc, tmp_path):
    code, _, stderr = mbslc(str(EXAMPLES / "four_bar.mbs"), "--faces", "-o",
                            str(tmp_path / "f"))
    assert code == 1
    assert stderr == (f"{EXAMPLES / 'four_bar.mbs'}: error: --faces splits the system by its "
                      "joint limits, and it has none\n")
    assert not (tmp_path / "f").exists()


def test_faces_errors_name_the_users_file(mbslc, tmp_path):
    # a URDF robot without limit statements (the UR5's ranges are 4 pi: no limit), and a
    # CUIK system, whose limits are equations already: the message names the file given
    urdf = ROOT / "tests" / "urdf" / "ur5_joint_limited_robot.urdf"
    code, _, stderr = mbslc(str(urdf), "--faces", "-o", str(tmp_path / "f"))
    assert code == 1 and stderr.startswith(f"{urdf}: error: --faces splits the system by "
                                           "its joint limits, and it has none")
    cuik = ROOT / "tests" / "cuik-solutions" / "three_r.cuik"
    code, _, stderr = mbslc(str(cuik), "--faces", "-o", str(tmp_path / "f"))
    assert code == 1 and stderr == (f"{cuik}: error: --faces splits a system by its limit "
                                    "statements; a CUIK system holds its limits as equations "
                                    "already (give the .mbs, .urdf or .world file it came "
                                    "from)\n")
    assert not (tmp_path / "f").exists()
