"""CuikSuite's in_patch joint as MBSL's ``patch`` joint.

CuikSuite (src/CuikWorld/joint.c, NewInPatchJoint and GenerateJointEquations) puts a
point p of link A on the ruled surface of link B through its corners c0, c1, c2, c3,
S(u, v) = c0 + u·(c2 - c0) + v·(c1 - c0) + uv·(c0 - c1 - c2 + c3), u, v in [0, 1], and
holds A's unit vector n along the surface's normal N(u, v) = ∂S/∂u × ∂S/∂v there,
l·R_A·n = R_B·N(u, v) with l = |N| >= 0. The example file is CuikSuite's (GPLv3), read
from the shared folder or MBSL_CUIKSUITE's checkout, never copied; its equations
(SingleJoint__in_patch.links.cuik) are cuikequations' own output.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from mbsl.driver import compile_text, read_source
from mbsl.errors import MbslError
from mbsl.frontend.world import import_text, parse_world
from mbsl.numeric import NumericSystem, assembled_configurations, numeric_rank
from mbsl.passes import Options

from test_world import _fill, _frames, cuik_system, ours, world_file

NAME = "SingleJoint__in_patch"


def _patch_of(path):
    """The in_patch joint of a .world file as CuikSuite stores it: p, n (unit), the
    corners, in the links' own frames."""
    w = parse_world(read_source(str(path)), str(path))
    (j,) = [j for j in w.joints if j.kind == "in_patch"]
    p0, p1, *corners = (np.array(p, dtype=float) for p in j.points)
    n = (p1 - p0) / np.linalg.norm(p1 - p0)
    return j.links[0][0], j.links[1][0], p0, n, corners


def _surface(corners, u, v):
    c0, c1, c2, c3 = corners
    a, b, d = c2 - c0, c1 - c0, c0 - c1 - c2 + c3
    return c0 + u * a + v * b + u * v * d, np.cross(a + v * d, b + u * d)


def _configurations(name=NAME, count=10):
    imported, system = ours(name)
    num, configs = assembled_configurations(system, count=count)
    assert len(configs) == count, f"{len(configs)} assembled configurations"
    return imported, system, num, configs


def test_the_example_imports_as_a_patch_joint():
    path = world_file(NAME)
    imported = import_text(read_source(str(path)), str(path))
    (line,) = [l for l in imported.text.splitlines() if l.startswith("patch ")]
    assert line.startswith("patch j1: link(0, 0, 0) -- ground(0, 0, 0) normal (-1, 0, 0) "
                           "corners (1, 0, 0.5), (0, 1, 0.5), (1, 1, 0)"), line
    assert "# line 74: in_patch link -- ground" in line


def test_the_point_is_on_the_patch_along_its_normal():
    """At our configurations, recomputed from the .world file alone (numpy): A's point is
    S(u, v) at our j1_u, j1_v, in [0, 1], and A's normal is N(u, v)'s direction."""
    imported, system, num, configs = _configurations()
    a, b, p, n, corners = _patch_of(world_file(NAME))
    names = list(num.names)
    spread = []
    for q in configs:
        frames = _frames(names, imported, q, system)
        (ra, oa), (rb, ob) = frames[a], frames[b]
        u, v = q[names.index("j1_u")], q[names.index("j1_v")]
        assert -1e-12 <= u <= 1 + 1e-12 and -1e-12 <= v <= 1 + 1e-12
        s, normal = _surface(corners, u, v)
        assert np.allclose(oa + ra @ p, ob + rb @ s, atol=1e-9)
        world_n, world_normal = ra @ n, rb @ normal
        assert np.linalg.norm(np.cross(world_n, world_normal)) < 1e-9
        assert world_n @ world_normal > 0  # the same side, as CuikSuite's l >= 0
        spread.append((u, v))
    # the configurations are spread over the patch, not one point of it
    assert np.ptp(np.array(spread), axis=0).min() > 0.1


def test_cuiksuite_equations_hold_with_our_patch_coordinates():
    """CuikSuite's own system for the example, its link variables and its patch
    coordinates u, v (and w = uv, and l) all taken from ours, nothing solved for: every
    equation holds, every variable is in CuikSuite's range, and its solution set there has
    the dimension of ours (3)."""
    imported, system, num, configs = _configurations()
    csys = NumericSystem.from_system(cuik_system(NAME))
    names = list(num.names)
    prefix = "in_patch_link_ground"
    for q in configs:
        x, free = _fill(csys, _frames(names, imported, q, system))
        u, v, l = (q[names.index(f"j1_{k}")] for k in "uvl")
        for k, value in (("u", u), ("v", v), ("w", u * v), ("l", l)):
            x[csys.names.index(f"{prefix}_{k}_0")] = value
        assert not np.isnan(x).any(), [csys.names[i] for i in np.flatnonzero(np.isnan(x))]
        f = csys.F(x)
        assert np.max(np.abs(f)) < 1e-9, (np.argmax(np.abs(f)), f)
        assert np.all(x >= csys.lo - 1e-9) and np.all(x <= csys.hi + 1e-9)
        assert csys.n - numeric_rank(csys.J(x)) == 3


def test_the_norm_range_is_cuiksuites():
    """l's range: CuikSuite's interval bound of |N| over the patch ([0, 1.87082869339] in
    its .links.cuik)."""
    _, system = ours(NAME)
    (var,) = [v for v in system.variables if v.name == "j1_l"]
    assert float(var.lo) == 0.0 and abs(float(var.hi) - 1.87082869339) < 1e-9


def test_check_mobility_is_three(mbslc):
    code, out, err = mbslc("check", str(world_file(NAME)))
    assert code == 0, err
    assert "(no redundant equation)" in out, out
    assert "mobility (numerical): 3" in out and "3×1 (patch) = 3" in out, out


def test_the_imported_text_compiles_as_it_is(mbslc, tmp_path):
    """The .mbs that 'mbslc import' writes is a mechanism of its own: the same system."""
    out_file = tmp_path / "in_patch.mbs"
    code, _, err = mbslc("import", str(world_file(NAME)), "-o", str(out_file))
    assert code == 0, err
    code, out, err = mbslc("check", str(out_file))
    assert code == 0, err
    assert "mobility (numerical): 3" in out, out


# ------------------------------------------------------------- MBSL's own patch joint

ON_A_TURNING_BODY = """\
spatial
body table, puck
revolute r: ground(0, 0, 0) -- table(0, 0, 0) axis (0, 0, 1)
patch p: puck(0, 0, 0) -- table(1, 0, 0) normal (0, 0, 1) corners (2, 0, 0), (1, 1, 0.5), (2, 1, 0)
point P = puck(0, 0, 0)
"""


def test_a_patch_on_a_turning_body(mbslc, tmp_path):
    """The patch on a body that turns (a table about z): w = u·v is a variable, so no
    equation's degree exceeds 2, and the puck's point stays on the turning patch: 1 + 3
    freedoms."""
    f = tmp_path / "table.mbs"
    f.write_text(ON_A_TURNING_BODY)
    system = compile_text(ON_A_TURNING_BODY, str(f), Options(outputs=("puck",)))
    names = {v.name for v in system.variables}
    assert {"p_u", "p_v", "p_w", "p_l"} <= names
    code, out, err = mbslc("check", str(f))
    assert code == 0, err
    assert "(no redundant equation)" in out and "mobility (numerical): 4" in out, out
    num, configs = assembled_configurations(system, count=5)
    assert len(configs) == 5
    vn = list(num.names)
    corners = [np.array(c, dtype=float) for c in
               ((1, 0, 0), (2, 0, 0), (1, 1, 0.5), (2, 1, 0))]
    for q in configs:
        val = dict(zip(vn, q))
        c, s = val["c_r"], val["s_r"]
        rt = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        rp = np.array([[val[f"puck_{a}{k}"] for a in "uvw"] for k in "xyz"])
        sp, normal = _surface(corners, val["p_u"], val["p_v"])
        assert abs(val["p_w"] - val["p_u"] * val["p_v"]) < 1e-9
        assert np.allclose([val[f"puck_{k}"] for k in "xyz"], rt @ sp, atol=1e-9)
        assert np.linalg.norm(np.cross(rp[:, 2], rt @ normal)) < 1e-9
        assert rp[:, 2] @ (rt @ normal) > 0


@pytest.mark.parametrize("text, message", [
    ("planar\nbody b\npatch p: b(0, 0) -- ground(0, 0) normal (0, 1) corners (1, 0), (0, 1), "
     "(1, 1)\n", "needs a spatial mechanism"),
    ("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) corners (1, 0, 0), (0, 1, 0), "
     "(1, 1, 0)\n", "needs 'normal'"),
    ("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) normal (0, 0, 1)\n",
     "needs 'corners'"),
    ("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) normal (0, 0, 1) corners "
     "(1, 1, 0), (0, 1, 0), (1, 0, 0)\n", "corners are out of order"),
    ("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) normal (0, 0, 1) corners "
     "(0, 0, 0), (0, 1, 0), (1, 1, 0)\n", "sides of nonzero length"),
    ("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) normal (0, 0, 0) corners "
     "(1, 0, 0), (0, 1, 0), (1, 1, 0)\n", "zero vector"),
])
def test_patch_errors_are_located(text, message, tmp_path):
    with pytest.raises(MbslError) as info:
        compile_text(text, str(tmp_path / "m.mbs"), Options())
    d = info.value.diagnostic
    assert message in d.message, d.message
    assert d.span is not None and d.span.line == 3


def test_a_null_in_patch_normal_is_a_located_error(tmp_path):
    text = ("[LINKS]\nground\nlink\n[JOINTS]\nin_patch: link (0,0,0) (0,0,0)\n"
            "  ground (0,0,0) (1,0,0) (0,1,0) (1,1,0)\n")
    with pytest.raises(MbslError) as info:
        import_text(text, str(tmp_path / "w.world"))
    d = info.value.diagnostic
    assert "null normal" in d.message and d.span.line == 5, d.message


def test_a_limit_on_a_patch_coordinate(tmp_path, mbslc):
    """p_u is a distance-like variable: 'limit p_u in [0.2, 0.8]' narrows its range within
    the patch's [0, 1] and is a limit like a leg's (no redundant equation)."""
    f = tmp_path / "l.mbs"
    f.write_text("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) normal (0, 0, 1) "
                 "corners (1, 0, 0), (0, 1, 0), (1, 1, 0)\nlimit p_u in [0.2, 0.8]\n"
                 "output b.x\n")
    system = compile_text(f.read_text(), str(f), Options())
    (var,) = [v for v in system.variables if v.name == "p_u"]
    assert abs(float(var.lo) - 0.2) < 1e-12 and abs(float(var.hi) - 0.8) < 1e-12
    code, out, err = mbslc("check", str(f))
    assert code == 0, err
    assert "(no redundant equation)" in out and "mobility (numerical): 3" in out, out


def test_a_patch_joint_itself_is_no_variable(tmp_path):
    text = ("spatial\nbody b\npatch p: b(0, 0, 0) -- ground(0, 0, 0) normal (0, 0, 1) "
            "corners (1, 0, 0), (0, 1, 0), (1, 1, 0)\noutput p\n")
    with pytest.raises(MbslError) as info:
        compile_text(text, str(tmp_path / "m.mbs"), Options())
    d = info.value.diagnostic
    assert "is a patch: it has no variable" in d.message and "J_u and J_v" in d.message
    assert d.span.line == 4
