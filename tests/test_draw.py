"""mbslc draw and trace --draw: the picture's geometry against the mechanism's.

Configurations are built here from the geometry directly (numpy, no IR): the
four-bar closed by intersecting two circles, the 3R arm and the slider-crank
by their forward kinematics, the planar Stewart platform from its pose. The
drawn joint ends must coincide, named points sit where the kinematics puts
them, and the four-bar's singular panels are its dead centres.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import textwrap

import numpy as np
import pytest

from conftest import EXAMPLES, compile_example
from mbsl.draw import (TOLERANCE, Geometry, PhiCheck, check_configuration, configuration,
                       figure, pick_configurations, trace_figure)
from mbsl.errors import MbslError
from mbsl.numeric import NumericSystem
from mbsl.trace import trace

PNG = b"\x89PNG\r\n\x1a\n"


def _joint(scene, name):
    return next(j for j in scene.joints if j.name == name)


def _anchor(scene, body, label):
    return next(p for lab, p in scene.bodies[body] if lab == label)


def four_bar_config(theta, branch=1):
    """The four-bar of examples/four_bar.mbs closed at crank angle theta: B on the crank's
    circle, C where the coupler's and the rocker's circles meet."""
    a, b, c, d = 1.0, 3.0, 2.5, 3.0
    B = a * np.array([np.cos(theta), np.sin(theta)])
    D = np.array([d, 0.0])
    e = np.linalg.norm(D - B)
    along = (e * e + b * b - c * c) / (2 * e)
    h = np.sqrt(b * b - along * along)
    u = (D - B) / e
    C = B + along * u + branch * h * np.array([-u[1], u[0]])
    cp, rk = (C - B) / b, (C - D) / c
    values = {"c_j1": B[0] / a, "s_j1": B[1] / a, "c_coupler": cp[0], "s_coupler": cp[1],
              "c_j4": rk[0], "s_j4": rk[1]}
    return values, B, C


@pytest.fixture(scope="module")
def four_bar():
    return compile_example("four_bar")


# --------------------------------------------------------------- geometry
@pytest.mark.parametrize("theta,branch", [(0.7, 1), (2.0, -1), (-1.2, 1)])
def test_four_bar_drawn_at_a_closed_configuration(four_bar, theta, branch):
    values, B, C = four_bar_config(theta, branch)
    # the configuration built from the geometry satisfies Phi (relative residual)
    assert check_configuration(four_bar, values) < 1e-12
    scene = Geometry(four_bar).scene(values)
    for j in scene.joints:  # every revolute joint's two ends at one point
        assert j.kind == "revolute"
        assert np.max(np.abs(j.a - j.b)) < 1e-9, j.name
    assert np.allclose(_joint(scene, "j1").a, [0, 0], atol=1e-12)
    assert np.allclose(_joint(scene, "j2").a, B, atol=1e-12)
    assert np.allclose(_joint(scene, "j3").b, C, atol=1e-12)
    assert np.allclose(_joint(scene, "j4").a, [3, 0], atol=1e-12)
    # each body is drawn through its two joints
    assert {lab for lab, _ in scene.bodies["coupler"]} == {"j2", "j3"}
    assert np.allclose(_anchor(scene, "coupler", "j3"), C, atol=1e-12)
    assert np.allclose(_anchor(scene, "rocker", "j4"), [3, 0], atol=1e-12)


def test_four_bar_open_configuration_is_refused(four_bar):
    values, _, _ = four_bar_config(0.7)
    values["c_j4"], values["s_j4"] = np.cos(0.3), np.sin(0.3)  # the rocker off the coupler
    with pytest.raises(MbslError, match="does not satisfy Phi: residual") as exc:
        check_configuration(four_bar, values)
    assert "closure of revolute" in exc.value.diagnostic.notes[0].message


def test_tolerance_is_relative(four_bar):
    values, _, _ = four_bar_config(0.7)
    check = PhiCheck(four_bar)
    x = np.array([values[n] for n in check.q])
    assert np.max(check.relative(x)) < 1e-14
    values["c_j1"] += 0.5 * TOLERANCE  # below the tolerance: accepted
    assert check_configuration(four_bar, values) <= TOLERANCE
    values["c_j1"] += 10 * TOLERANCE
    with pytest.raises(MbslError):
        check_configuration(four_bar, values)


def test_three_r_point_at_the_forward_kinematics():
    system = compile_example("three_r_joints")
    q1, q2, q3 = 0.4, -0.9, 0.6
    l1, l2, l3 = 4.0, 2.0, 1.0
    t1, t2, t3 = q1, q1 + q2, q1 + q2 + q3
    J2 = l1 * np.array([np.cos(t1), np.sin(t1)])
    J3 = J2 + l2 * np.array([np.cos(t2), np.sin(t2)])
    P = J3 + l3 * np.array([np.cos(t3), np.sin(t3)])
    values = {"c_j1": np.cos(t1), "s_j1": np.sin(t1), "c_link2": np.cos(t2),
              "s_link2": np.sin(t2), "c_link3": np.cos(t3), "s_link3": np.sin(t3),
              "P_x": P[0], "P_y": P[1]}
    geometry = Geometry(system)
    assert set(geometry.names) <= set(values)
    scene = geometry.scene(values)
    for j in scene.joints:
        assert np.max(np.abs(j.a - j.b)) < 1e-9
    assert np.allclose(_joint(scene, "j2").a, J2, atol=1e-12)
    assert np.allclose(_joint(scene, "j3").a, J3, atol=1e-12)
    (name, body, p), = scene.points
    assert (name, body) == ("P", "link3") and np.allclose(p, P, atol=1e-12)


def test_slider_crank_slider_on_its_axis():
    system = compile_example("slider_crank_joints")
    r, L, th = 1.0, 3.0, 0.8
    s = r * np.cos(th) + np.sqrt(L * L - (r * np.sin(th)) ** 2)
    crank = r * np.array([np.cos(th), np.sin(th)])
    rod = (np.array([s, 0.0]) - crank) / L
    values = {"c_th": np.cos(th), "s_th": np.sin(th), "c_conrod": rod[0], "s_conrod": rod[1],
              "s": s}
    scene = Geometry(system).scene(values)
    slide = _joint(scene, "s")
    assert slide.kind == "prismatic"
    assert np.allclose(slide.a, [0, 0]) and np.allclose(slide.b, [s, 0], atol=1e-12)
    assert np.allclose(slide.direction, [1, 0], atol=1e-12)
    wrist = _joint(scene, "wrist")
    assert np.max(np.abs(wrist.a - wrist.b)) < 1e-9 and np.allclose(wrist.a, [s, 0])


def test_stewart_legs_between_their_points():
    system = compile_example("planar_stewart_legs")
    x, y, phi = 0.3, 1.5, 0.25
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    A = {1: np.array([-1.0, 0]), 2: np.array([1.0, 0]), 3: np.array([2.0, 0])}
    Bl = {1: np.array([-1.0, 0]), 2: np.array([-1.0, 0]), 3: np.array([1.0, 0])}
    B = {k: np.array([x, y]) + R @ v for k, v in Bl.items()}
    values = {"P_x": x, "P_y": y, "c_platform": np.cos(phi), "s_platform": np.sin(phi)}
    values.update({f"l{k}": np.linalg.norm(B[k] - A[k]) for k in A})
    scene = Geometry(system).scene(values)
    for k in A:
        leg = _joint(scene, f"l{k}")
        assert leg.kind == "leg"
        assert np.allclose(leg.a, A[k]) and np.allclose(leg.b, B[k], atol=1e-12)
    where = {name: p for name, _, p in scene.points}
    assert np.allclose(where["B2"], B[2]) and np.allclose(where["P"], [x, y])


def test_assembled_configuration_satisfies_phi_inside_the_ranges(four_bar):
    config, which, residual = configuration(four_bar)
    assert which == "assembled configuration" and residual < 1e-9
    again, _, _ = configuration(four_bar)
    assert again == config  # a fixed seed
    num = PhiCheck(four_bar).num
    x = np.array([config[n] for n in num.names])
    assert np.all(x > num.lo) and np.all(x < num.hi)


def test_figure_has_one_equal_aspect_axes(four_bar):
    values, _, _ = four_bar_config(0.7)
    fig = figure(Geometry(four_bar).scene(values), "four_bar: test")
    (ax,) = fig.axes
    assert ax.get_aspect() == 1.0 and ax.get_title() == "four_bar: test"


# -------------------------------------------------------------------- CLI
def test_cli_draw_png_svg_pdf(mbslc, tmp_path):
    for ext, head in (("png", PNG), ("svg", b"<svg"), ("pdf", b"%PDF")):
        out = tmp_path / f"m.{ext}"
        code, stdout, err = mbslc("draw", str(EXAMPLES / "three_r_joints.mbs"), "-o", str(out))
        assert code == 0, err
        data = out.read_bytes()
        assert (data[:8] == head) if ext == "png" else (head in data[:2000])
        assert stdout == (f"three_r_joints: drew 3 bodies, 3 joints, 1 point at the assembled "
                          f"configuration (relative residual of Phi {stdout.split('Phi ')[1][:7]}"
                          f"); wrote {out}\n")
    svg = (tmp_path / "m.svg").read_bytes()
    assert svg.lstrip().startswith(b"<?xml") and b"<svg" in svg[:1000]
    again = tmp_path / "again.svg"
    mbslc("draw", str(EXAMPLES / "three_r_joints.mbs"), "-o", str(again))
    assert again.read_bytes() == svg  # reproducible


def test_cli_draw_default_name(mbslc, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = mbslc("draw", str(EXAMPLES / "four_bar.mbs"))
    assert code == 0, err
    assert (tmp_path / "four_bar_draw.png").read_bytes()[:8] == PNG
    assert out.endswith("wrote four_bar_draw.png\n")


@pytest.fixture(scope="module")
def four_bar_csv(tmp_path_factory):
    """The dead centres of the four-bar, as trace --csv writes them."""
    from mbsl.cli import main
    path = tmp_path_factory.mktemp("csv") / "fb.csv"
    assert main(["trace", str(EXAMPLES / "four_bar.mbs"), "--csv", str(path), "-q",
                 "--points", "60"]) == 0
    return path


def test_draw_at_a_csv_row_uses_that_row(four_bar, four_bar_csv, mbslc, tmp_path):
    lines = four_bar_csv.read_text().splitlines()
    header = lines[0].split(",")
    assert len(lines) >= 3
    for k in (0, 1):
        row = dict(zip(header, map(float, lines[k + 1].split(","))))
        config, which, residual = configuration(four_bar, str(four_bar_csv), k)
        assert which == f"row {k} of fb.csv" and residual < 1e-9
        assert config == row
        scene = Geometry(four_bar).scene(config)
        B, C = _joint(scene, "j2").a, _joint(scene, "j3").a
        assert np.allclose(B, [row["c_j1"], row["s_j1"]], atol=1e-12)
        # a dead centre: crank and coupler aligned
        cross = B[0] * (C - B)[1] - B[1] * (C - B)[0]
        assert abs(cross) < 1e-8
    out = tmp_path / "dead.png"
    code, stdout, err = mbslc("draw", str(EXAMPLES / "four_bar.mbs"), "--at", str(four_bar_csv),
                              "--row", "1", "-o", str(out))
    assert code == 0, err
    assert "at row 1 of fb.csv" in stdout and out.read_bytes()[:8] == PNG


def test_draw_at_three_r_trace_csv(mbslc, tmp_path):
    csv = tmp_path / "t.csv"
    assert mbslc("trace", str(EXAMPLES / "three_r_joints.mbs"), "--csv", str(csv), "-q",
                 "--points", "20")[0] == 0
    lines = csv.read_text().splitlines()
    k = len(lines) // 2
    row = dict(zip(lines[0].split(","), map(float, lines[k + 1].split(","))))
    system = compile_example("three_r_joints")
    config, _, _ = configuration(system, str(csv), k)
    (_, _, p), = Geometry(system).scene(config).points
    assert np.allclose(p, [row["P_x"], row["P_y"]], atol=1e-9)


def test_draw_errors(mbslc, tmp_path, four_bar_csv):
    out = tmp_path / "x.png"
    four = str(EXAMPLES / "four_bar.mbs")
    # a file without a mechanism
    code, _, err = mbslc("draw", str(EXAMPLES / "three_r.mbs"), "-o", str(out))
    assert code == 1 and "draw needs a mechanism: bodies and joints" in err
    assert "three_r.mbs" in err and "Traceback" not in err
    # a row past the end
    code, _, err = mbslc("draw", four, "--at", str(four_bar_csv), "--row", "99", "-o", str(out))
    assert code == 1 and f"{four_bar_csv}:1:1: error: --row 99:" in err and "rows (0 to" in err
    # missing columns
    bad = tmp_path / "bad.csv"
    bad.write_text("c_j1,s_j1\n1,0\n")
    code, _, err = mbslc("draw", four, "--at", str(bad), "-o", str(out))
    assert code == 1 and f"{bad}:1:1: error: the CSV has no column for c_coupler" in err
    # a value that is not a number, located at its column
    lines = four_bar_csv.read_text().splitlines()
    cells = lines[1].split(",")
    cells[3] = "oops"
    bad.write_text(lines[0] + "\n" + ",".join(cells) + "\n")
    code, _, err = mbslc("draw", four, "--at", str(bad), "-o", str(out))
    col = len(",".join(cells[:3])) + 2
    assert code == 1 and f"{bad}:2:{col}: error: row 0: 'oops' (column s_j1) is not a number" in err
    # a row that is not a configuration: the residual, located at the row, nothing drawn
    cells = lines[2].split(",")
    cells[2] = repr(float(cells[2]) + 0.01)
    bad.write_text(lines[0] + "\n" + lines[1] + "\n" + ",".join(cells) + "\n")
    code, _, err = mbslc("draw", four, "--at", str(bad), "--row", "1", "-o", str(out))
    assert code == 1 and f"{bad}:3:1: error: row 1 of '{bad}' does not satisfy Phi: " \
                         "residual" in err
    j1_line = next(k for k, line in enumerate(open(four).read().splitlines(), start=1)
                   if line.startswith("revolute j1"))
    assert f"four_bar.mbs:{j1_line}:1: note: equation" in err and "circle of angle j1" in err
    # --row without --at; an empty CSV; a bad picture name
    assert "--row needs --at" in mbslc("draw", four, "--row", "2", "-o", str(out))[2]
    bad.write_text("")
    assert "is empty" in mbslc("draw", four, "--at", str(bad), "-o", str(out))[2]
    assert "picture format" in mbslc("draw", four, "-o", str(tmp_path / "x.txt"))[2]
    assert not out.exists()


def test_draw_mechanism_that_does_not_assemble(mbslc, tmp_path):
    f = tmp_path / "apart.mbs"
    f.write_text(textwrap.dedent("""\
        mechanism apart
        planar
        body a, b
        revolute j1: ground(0, 0) -- a(0, 0)
        revolute j2: ground(10, 0) -- b(0, 0)
        revolute j3: a(1, 0) -- b(1, 0)
        """))
    out = tmp_path / "x.png"
    code, _, err = mbslc("draw", str(f), "-o", str(out))
    assert code == 1 and "no assembled configuration found" in err and not out.exists()


# ------------------------------------------------------------ trace --draw
@pytest.fixture(scope="module")
def four_bar_trace(four_bar):
    num = NumericSystem.from_system(four_bar)
    return num, trace(num, n_seeds=60, step=0.05, seed=0)


def test_trace_draw_panels_are_dead_centres(four_bar, four_bar_trace):
    num, result = four_bar_trace
    angles = {a.name: (a.cos, a.sin) for a in four_bar.angles}
    for n in (1, 3, 4):
        fig, scenes = trace_figure(result, num, ("j4", "j1"), angles, "four_bar", four_bar, n)
        assert len(scenes) == n and len(fig.axes) == 1 + n
        assert fig.axes[1].get_title().startswith("1: j4 = ")
        for scene in scenes:  # every panel is a dead centre: crank and coupler aligned
            B, C = _joint(scene, "j2").a, _joint(scene, "j3").a
            assert abs(B[0] * (C - B)[1] - B[1] * (C - B)[0]) < 1e-8
            assert max(np.max(np.abs(j.a - j.b)) for j in scene.joints) < 1e-9
    # the four configurations are distinct; asking for more gives those four
    fig, scenes = trace_figure(result, num, ("j4", "j1"), angles, "four_bar", four_bar, 8)
    assert len(scenes) == 4 and len(fig.axes) == 5
    ends = np.array([_joint(s, "j3").a for s in scenes])
    assert min(np.linalg.norm(ends[i] - ends[k]) for i in range(4) for k in range(i)) > 0.1


def test_pick_configurations_spread_out():
    system = compile_example("three_r_joints")
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=40, step=0.05, seed=0)
    q = list(Geometry(system).names)
    picks = pick_configurations(result, num, q, 5)
    assert len(picks) == 5
    again = pick_configurations(result, num, q, 5)
    assert all(np.array_equal(a, b) for a, b in zip(picks, again))  # deterministic
    qi = [num.index(n) for n in q]
    scale = (num.hi - num.lo)[qi]
    z = np.array([p[qi] / scale for p in picks])
    gaps = [np.max(np.abs(z[i] - z[k])) for i in range(5) for k in range(i)]
    # farthest-point sampling: no two picks closer than a tenth of the ranges
    assert min(gaps) > 0.1
    assert all(num.residual(p) < 1e-9 for p in picks)


def test_cli_trace_draw(mbslc, tmp_path):
    out = tmp_path / "t.png"
    code, stdout, err = mbslc("trace", str(EXAMPLES / "four_bar.mbs"), "--draw", "2", "-o",
                              str(out), "--points", "60", "-q")
    assert code == 0, err
    assert "; the mechanism at 2 configurations; wrote" in stdout
    assert out.read_bytes()[:8] == PNG
    code, _, err = mbslc("trace", str(EXAMPLES / "four_bar.mbs"), "--draw", "2")
    assert code == 1 and "--draw needs -o" in err
    code, _, err = mbslc("trace", str(EXAMPLES / "four_bar.mbs"), "--draw", "13", "-o", str(out))
    assert code == 1 and "1 to 12" in err
    code, _, err = mbslc("trace", str(EXAMPLES / "four_bar.mbs"), "--draw", "2", "--compare",
                         str(tmp_path / "x.sol"), "-o", str(out))
    assert code == 1 and "--draw and --compare make different pictures" in err
    code, _, err = mbslc("trace", str(EXAMPLES / "three_r.mbs"), "--draw", "2", "-o",
                         str(tmp_path / "n.png"))
    assert code == 1 and "draw needs a mechanism" in err and not (tmp_path / "n.png").exists()


def test_trace_draw_with_nothing_singular(mbslc, tmp_path):
    """A crank-rocker has no singularity with respect to its crank (|B - D| stays in
    [d - a, d + a] = [2, 4], never b - c or b + c): the plain empty picture, no panels."""
    f = tmp_path / "fb.mbs"
    f.write_text((EXAMPLES / "four_bar.mbs").read_text().replace("singular wrt outputs",
                                                                 "singular wrt inputs"))
    out = tmp_path / "e.png"
    code, stdout, err = mbslc("trace", str(f), "--draw", "2", "-o", str(out), "-q",
                              "--points", "40")
    assert code == 0, err
    assert "no singular configuration found" in stdout and "the mechanism at" not in stdout
    assert out.read_bytes()[:8] == PNG


def test_draw_is_not_imported_by_the_compiler():
    import subprocess
    import sys

    from conftest import ROOT
    code = ("import sys, io, contextlib\nfrom mbsl.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['examples/four_bar.mbs'])\n"
            "print('mbsl.draw' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "False False"


def test_draw_with_the_options_trace_was_given(mbslc, tmp_path):
    """--simplify leaves the eliminated variables out of the CSV: draw needs the same
    options, and says which columns are missing without them."""
    csv, out = tmp_path / "s.csv", tmp_path / "s.png"
    f = str(EXAMPLES / "planar_stewart_legs.mbs")
    assert mbslc("trace", f, "--simplify", "--csv", str(csv), "-q", "--points", "20")[0] == 0
    code, stdout, err = mbslc("draw", f, "--simplify", "--at", str(csv), "--row", "3",
                              "-o", str(out))
    assert code == 0, err
    assert "at row 3 of s.csv" in stdout and out.read_bytes()[:8] == PNG
    code, _, err = mbslc("draw", f, "--at", str(csv), "-o", str(tmp_path / "t.png"))
    assert code == 1 and "no column for l1, l2, l3" in err and "--simplify" in err


def test_spatial_mechanism_drawn_in_3d(mbslc, tmp_path):
    """A spatial mechanism is drawn on 3-D axes; its geometry is right: every leg runs from
    its base point (constant) to its platform point, and its length is the leg variable."""
    system = compile_example("gough_stewart")
    config, _, _ = configuration(system)
    scene = Geometry(system).scene(config)
    assert scene.dim == 3
    rb, tb = 1.0, np.radians(15)
    bases = [(rb * np.cos(a), rb * np.sin(a), 0.0)
             for a in (-tb, tb, 2 * np.pi / 3 - tb, 2 * np.pi / 3 + tb, 4 * np.pi / 3 - tb,
                       4 * np.pi / 3 + tb)]
    legs = [j for j in scene.joints if j.kind == "leg"]
    assert len(legs) == 6
    for j, base in zip(legs, bases):
        assert np.allclose(j.a, base, atol=1e-12)
        assert abs(np.linalg.norm(j.b - j.a) - config[j.name]) < 1e-9
    out = tmp_path / "g.png"
    code, stdout, err = mbslc("draw", str(EXAMPLES / "gough_stewart.mbs"), "-o", str(out))
    assert code == 0, err
    assert out.read_bytes()[:8] == PNG and "drew 1 body, 6 joints" in stdout
    from mbsl.draw import figure
    fig = figure(scene, "g")
    assert [a.name for a in fig.axes] == ["3d"]




def test_spatial_revolute_axes_are_drawn_in_the_world():
    """Each spatial revolute joint carries its axis, turned by its first body's rotation
    (the PUMA-like arm at forward kinematics: j2's axis is Rz(j1)·y, j4's is the forearm's
    x, j5's the first wrist body's y)."""
    import sys
    sys.path.insert(0, os.path.dirname(__file__))
    from test_pose import PUMA_NO_SECTION, puma_fk, rot
    from mbsl.driver import compile_text
    system = compile_text(PUMA_NO_SECTION, "puma_arm.mbs")
    q = np.array([0.3, -0.4, 0.9, 0.2, -1.1, 0.5])
    values, _ = puma_fk(q)
    scene = Geometry(system).scene(values)
    waist = rot([0, 0, 1], q[0])
    upper = waist @ rot([0, 1, 0], q[1])
    fore = upper @ rot([0, 1, 0], q[2])
    wrist1 = fore @ rot([1, 0, 0], q[3])
    expected = {"j1": [0, 0, 1], "j2": waist[:, 1], "j3": upper[:, 1], "j4": fore[:, 0],
                "j5": wrist1[:, 1]}
    for name, axis in expected.items():
        assert np.allclose(_joint(scene, name).direction, axis, atol=1e-12), name


# ------------------------------------------------ a CuikSuite .world file's link shapes
SHAPES_WORLD = """
[CONSTANTS]
l := 2
[LINKS]
base: box (-0.5,-0.5,-0.2) (0.5,0.5,0)
arm: cylinder 0.1 (0,0,0) (l,0,0)
     sphere 0.2 (l,0,0)
     body "arm.off"
tip: cylinder 0.05 (0,0,0) (0,1,0)
[JOINTS]
revolute: base (0,0,0) (0,0,1) arm (0,0,0) (0,0,1)
fix: arm tip Tx(l)
"""


def _world(tmp_path, text, name="shapes.world"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return str(path)


def _shape(scene, label):
    return next(s for s in scene.shapes if s.label.startswith(label))


def test_world_link_shapes_drawn_where_the_link_is(tmp_path):
    """A planar .world (a revolute about z): the arm's cylinder from the pivot to
    (2cos θ, 2sin θ), its sphere there, the cylinder of 'tip' (folded into the arm by
    'fix', along the arm's y) from there on, the ground's box still; radii kept."""
    from mbsl.driver import compile_file
    system = compile_file(_world(tmp_path, SHAPES_WORLD))
    geometry = Geometry(system)
    theta = 0.7
    scene = geometry.scene({"c_j1": np.cos(theta), "s_j1": np.sin(theta)})
    assert len(scene.shapes) == 4
    end = 2 * np.array([np.cos(theta), np.sin(theta)])
    arm = _shape(scene, "cylinder of arm")
    assert arm.radius == 0.1
    assert np.allclose(arm.points, [[0, 0], end], atol=1e-12)
    sphere = _shape(scene, "sphere of arm")
    assert sphere.radius == 0.2 and np.allclose(sphere.points, [end], atol=1e-12)
    tip = _shape(scene, "cylinder of tip")
    assert np.allclose(tip.points, [end, end + [-np.sin(theta), np.cos(theta)]], atol=1e-12)
    box = _shape(scene, "box of base")
    assert sorted(map(tuple, np.round(box.points, 12))) == sorted(
        [(x, y) for x in (-0.5, 0.5) for y in (-0.5, 0.5)] * 2)
    # the picture's extent takes the sphere's radius in
    assert scene.all_points()[:, 0].max() >= end[0] + 0.2 - 1e-12


def test_world_link_shapes_in_space_follow_the_joints(tmp_path):
    """A spatial .world (spherical joints; the arm's frame turned by C where a universal
    joint's axes ask it): at the assembled configuration, the arm's cylinder ends and its
    sphere's centre are where the joints put the arm's points, and a cylinder keeps its
    length."""
    from mbsl.driver import compile_file
    system = compile_file(_world(tmp_path, """
        [LINKS]
        base
        arm: cylinder 0.1 (0,0,0) (1,0,0)
             sphere 0.2 (1,0,0)
        tip: cylinder 0.05 (0,0,0) (1,0,0)
        [JOINTS]
        universal: base (0,0,0) (1,0,0) arm (0,0,0) (1,1,0)
        spherical: arm (1,0,0) tip (0,0,0)
        """))
    config, _, _ = configuration(system)
    scene = Geometry(system).scene(config)
    j1, j2 = _joint(scene, "j1"), _joint(scene, "j2")
    arm, tip = _shape(scene, "cylinder of arm"), _shape(scene, "cylinder of tip")
    assert np.allclose(arm.points[0], j1.b, atol=1e-9)
    assert np.allclose(arm.points[1], j2.a, atol=1e-9)
    assert np.allclose(_shape(scene, "sphere of arm").points[0], j2.a, atol=1e-9)
    assert np.allclose(tip.points[0], j2.b, atol=1e-9)
    assert abs(np.linalg.norm(tip.points[1] - tip.points[0]) - 1) < 1e-9
    assert abs(np.linalg.norm(arm.points[1] - arm.points[0]) - 1) < 1e-9
    figure(scene, "shapes")  # draws in 3-D without error


def test_cli_draw_world_shapes(mbslc, tmp_path):
    """mbslc import keeps the shapes as comments; mbslc draw draws them (and says so)."""
    path = _world(tmp_path, SHAPES_WORLD)
    code, out, err = mbslc("import", path)
    assert code == 0, err
    assert "# line 5: link 'arm': cylinder radius 0.1 arm(0, 0) -- arm(2, 0)\n" in out
    assert "# line 6: link 'arm': sphere radius 0.2 arm(2, 0)\n" in out
    assert "# line 8: link 'tip': cylinder radius 0.05 arm(2, 0) -- arm(2, 1)\n" in out
    assert "# line 4: link 'base': box corners ground(-0.5, -0.5), ground(0.5, 0.5)\n" in out
    assert "mesh (drawing only; meshes are not read)" in err
    picture = tmp_path / "s.svg"
    code, out, err = mbslc("draw", path, "-o", str(picture))
    assert code == 0, err
    assert "drew 1 body, 1 joint, 0 points, 4 shapes at" in out
    assert picture.read_bytes().startswith(b"<?xml")


def test_world_shapes_of_a_linkage_in_the_x_z_plane(mbslc, tmp_path):
    """Revolute axes along y: the plane is world x-z (MBSL's x, y), and a shape's points are
    written and drawn in it: the cylinder to (0, 0, 1) ends at the plane's (0, 1)."""
    from mbsl.driver import compile_file
    path = _world(tmp_path, """
        [LINKS]
        base
        arm: cylinder 0.1 (0,0,0) (0,0,1)
        [JOINTS]
        revolute: base (0,0,0) (0,1,0) arm (0,0,0) (0,1,0)
        """)
    code, out, err = mbslc("import", path)
    assert code == 0, err
    assert "# line 3: link 'arm': cylinder radius 0.1 arm(0, 0) -- arm(0, 1)\n" in out
    scene = Geometry(compile_file(path)).scene({"c_j1": 1.0, "s_j1": 0.0})
    assert np.allclose(_shape(scene, "cylinder of arm").points, [[0, 0], [0, 1]], atol=1e-12)
