"""The CuikSuite front end against CuikSuite's own equations.

The .world files are CuikSuite's examples (GPLv3), read from the shared folder
(../shared/cuik-world, or MBSL_CUIKSUITE naming a CuikSuite checkout whose
examples/ holds them): never copied here. Beside each, NAME.links.cuik holds
the kinematic equations CuikSuite's cuikequations wrote for it (LINKS
representation: every link's frame axes u, v, the dummy w = u×v split in w and
wp, positions where needed, joint auxiliaries as secondary variables).

For each file, at assembled configurations of our imported mechanism, every
link variable of CuikSuite's system is filled from our bodies' frames; the
remaining (secondary) variables are solved for with the link variables held;
then every equation of CuikSuite's holds to 1e-9 and every variable lies in
its range (so a configuration inside our limits is inside CuikSuite's
ranges), and the dimension of CuikSuite's solution set there (variables
minus rank) equals the mobility ``check`` reports.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import CUIKSUITE_VAR, SOLUTIONS, cuiksuite, cuiksuite_path
from mbsl.driver import compile_text, read_source
from mbsl.errors import MbslError
from mbsl.frontend import cuik
from mbsl.frontend.world import import_text
from mbsl.numeric import NumericSystem, assembled_configurations, numeric_rank
from mbsl.passes import Options

NAMES = """DoubleButterfly__DoubleButterfly FiveBars__FiveBars FourBars__FourBars
ParallelPlatform__Rotational Serial6R__Serial6R SingleJoint__in_patch SingleJoint__prismatic
SingleJoint__revolute SingleJoint__sph_prs_sph SingleJoint__sph_sph SingleJoint__spherical
SingleJoint__universal Trisector__Trisector UPU3__UPU3_Tsai WSSingularities__3R
WSSingularities__PlanarParallel Welding__Welding0D Welding__Welding1D""".split()

#: The files we refuse, with the construct the located error names and its line.
REFUSED = {
    "UPU3__UPU3_Tsai": ("[EQUATIONS]", 194),
}


def world_file(name: str) -> Path:
    """NAME.world from the shared folder or MBSL_CUIKSUITE's examples/ (skip, or fail in CI,
    where neither has it)."""
    folder, stem = name.split("__")
    return cuiksuite(f"cuik-world/{name}.world", f"{folder}/{stem}.world")


def links_cuik(name: str) -> Path:
    """CuikSuite's own equations for NAME.world (cuikequations' output: in the shared
    folder only)."""
    folder, stem = name.split("__")
    return cuiksuite(f"cuik-world/{name}.links.cuik", f"{folder}/{stem}.links.cuik")


def cuik_system(name: str):
    text = links_cuik(name).read_text(encoding="utf-8")
    # [SEARCH] MIN is CuikSuite's cost for its planners, not an equation
    text = re.sub(r"\[SEARCH\].*?(?=\n\[|\Z)", "", text, flags=re.S)
    return cuik.load(text, str(links_cuik(name)))


def _planar_frames(system, imported, names, x: np.ndarray) -> dict:
    """link -> (R, origin) at the configuration x of a planar import: each body's frame
    turns about the plane's normal by its angle (class_angles' cosine and sine), its
    origin at the quantities B.x, B.y in the plane and the import's height along the
    normal."""
    import sympy
    plane = imported.plane
    values = {sympy.Symbol(n): v for n, v in zip(names, x)}
    values.update({c.symbol: float(c.value) for c in system.constants})
    mech = system.mechanism
    e = np.array([plane.e1, plane.e2, plane.normal], dtype=float).T  # world <- plane
    poses = {}
    for body, height in plane.heights.items():
        if body == "ground":
            poses[body] = (np.eye(3), np.zeros(3))
            continue
        cs = mech.class_angles.get(body)
        c, s = (1.0, 0.0) if cs is None else (values[sympy.Symbol(cs[0])],
                                              values[sympy.Symbol(cs[1])])
        turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        xy = [float(mech.quantities[f"{body}.{k}"].expr.xreplace(values)) for k in "xy"]
        poses[body] = (e @ turn @ e.T, e @ np.array(xy + [height]))
    out = {}
    for link, (body, m, t) in imported.placement.items():
        r, o = poses[body]
        out[link] = (r @ np.array(m), o + r @ np.array(t))
    return out


def _frames(names, imported, x: np.ndarray, system=None) -> dict:
    """link -> (R, origin) at the configuration x of our system, from the bodies' pose
    variables (a body joined by prismatic joints shares its class's rotation names)."""
    if imported.plane is not None:
        return _planar_frames(system, imported, names, x)
    values = dict(zip(names, x))
    rot_names = {}
    for line in imported.text.splitlines():
        m = re.match(r"prismatic \w+: (\w+)\(.*?-- (\w+)\(", line)
        if m:
            rot_names.setdefault(m.group(2), m.group(1))
            rot_names.setdefault(m.group(1), m.group(2))
    out = {}
    poses = {}
    for link, (body, m, t) in imported.placement.items():
        if body == "ground":
            r, o = np.eye(3), np.zeros(3)
        else:
            b = body
            seen = set()
            while f"{b}_ux" not in values and b in rot_names and b not in seen:
                seen.add(b)
                b = rot_names[b]
            if b == "ground" or f"{b}_ux" not in values:
                r = np.eye(3)
            else:
                r = np.array([[values[f"{b}_{a}{c}"] for a in "uvw"] for c in "xyz"])
            o = np.array([values[f"{body}_{c}"] for c in "xyz"]) \
                if f"{body}_x" in values else None
        poses[body] = (r, o)
    _fixed_origins(imported.text, poses, values)
    for link, (body, m, t) in imported.placement.items():
        r, o = poses[body]
        out[link] = (r @ np.array(m), o + r @ np.array(t))
    return out


def _fixed_origins(text: str, poses: dict, values: dict) -> None:
    """The origins that are constants of our system (not variables), from the joints whose
    ends coincide: o_b = o_a + R_a·a - R_b·b, to a fixpoint."""
    num = r"\(([^()]*)\)"
    pairs = []
    for line in text.splitlines():
        m = re.match(rf"(?:revolute|spherical|universal) \w+: (\w+){num} -- (\w+){num}", line)
        if m:
            pairs.append((m.group(1), np.array([float(v) for v in m.group(2).split(",")]),
                          m.group(3), np.array([float(v) for v in m.group(4).split(",")])))
        m = re.match(rf"prismatic (\w+): (\w+){num} -- (\w+){num} along {num}", line)
        if m and m.group(1) in values:
            d = values[m.group(1)] * np.array([float(v) for v in m.group(6).split(",")])
            pairs.append((m.group(2), np.array([float(v) for v in m.group(3).split(",")]) + d,
                          m.group(4), np.array([float(v) for v in m.group(5).split(",")])))
    changed = True
    while changed:
        changed = False
        for a, pa, b, pb in pairs:
            for (x, px), (y, py) in (((a, pa), (b, pb)), ((b, pb), (a, pa))):
                if poses[x][1] is not None and poses[y][1] is None:
                    rx, ox = poses[x]
                    ry, _ = poses[y]
                    poses[y] = (ry, ox + rx @ px - ry @ py)
                    changed = True
    missing = [b for b, (_, o) in poses.items() if o is None]
    assert not missing, f"no joint fixes the origins of {missing}"


def _link_bases(path) -> dict:
    """link -> (v1, v2, s): the vectors of the link's frame whose world directions are its
    variables u, v in CuikSuite's LINKS representation, and the sine between them. As
    CuikSuite's world.c (InitWorldKinCS) and link.c (ChangeLinkReferenceFrame) do: in a
    mechanism of revolute joints only, a link with exactly two revolute joints whose axes
    are far from parallel (|cos| < 0.9) takes those axes (in joint order, each from its
    first point to its second on the link); every other link its frame's x and y."""
    from mbsl.frontend.world import parse_world
    w = parse_world(read_source(str(path)), str(path))
    out = {}
    if not w.joints or any(j.kind != "revolute" for j in w.joints):
        return out
    for link in w.links:
        axes = []
        for j in w.joints:
            for k, (name, _) in enumerate(j.links):
                if name == link.name:
                    p, q = j.points[2 * k], j.points[2 * k + 1]
                    axes.append(np.subtract(q, p) / np.linalg.norm(np.subtract(q, p)))
        if len(axes) != 2:
            continue
        c = float(axes[0] @ axes[1])
        if abs(c) < 0.9:
            out[link.name] = (axes[0], axes[1], float(np.sqrt(1 - c * c)))
    return out


def _fill(csys: NumericSystem, frames: dict, bases: dict = {}) -> tuple[np.ndarray, list]:
    """CuikSuite's link variables from our frames; the indices of the others."""
    x = np.full(csys.n, np.nan)
    for link, (r, o) in frames.items():
        u, v = r[:, 0], r[:, 1]
        s = 1.0
        if link in bases:
            v1, v2, s = bases[link]
            u, v = r @ v1, r @ v2
        w = {"x": (u[1] * v[2] / s, u[2] * v[1] / s), "y": (u[2] * v[0] / s, u[0] * v[2] / s),
             "z": (u[0] * v[1] / s, u[1] * v[0] / s)}
        for k, c in enumerate("xyz"):
            for name, value in ((f"{link}_u_{c}", u[k]), (f"{link}_v_{c}", v[k]),
                                (f"{link}_w_{c}", w[c][0]), (f"{link}_wp_{c}", w[c][1]),
                                (f"{link}_r_{c}", o[k])):
                if name in csys.names:
                    x[csys.names.index(name)] = value
    free = [i for i in range(csys.n) if np.isnan(x[i])]
    return x, free


def _solve_rest(csys: NumericSystem, x: np.ndarray, free: list, rng) -> np.ndarray:
    """Gauss-Newton over the free variables, the link variables held."""
    best = None
    for attempt in range(20):
        y = x.copy()
        lo, hi = csys.lo[free], csys.hi[free]
        low, high = np.maximum(lo, -2), np.minimum(hi, 2)
        far = low > high  # a range away from [-2, 2]: its first 4
        low[far], high[far] = lo[far], np.minimum(hi[far], lo[far] + 4)
        y[free] = rng.uniform(low, high)
        for _ in range(60):
            f = csys.F(y)
            if np.max(np.abs(f)) < 1e-13:
                break
            j = csys.J(y)[:, free]
            step = np.linalg.lstsq(j, -f, rcond=None)[0]
            y[free] += step
        res = np.max(np.abs(csys.F(y)))
        inside = np.all(y >= csys.lo - 1e-9) and np.all(y <= csys.hi + 1e-9)
        if best is None or (inside, -res) > best[0]:
            best = ((inside, -res), y)
        if res < 1e-11 and inside:
            break
    return best[1]


_CACHE: dict = {}


def ours(name: str, path=None):
    """Our import of a CuikSuite example (or of the file at path) and its system, with every
    body's pose a variable where it varies (spatial: to read the frames)."""
    if name not in _CACHE:
        path = path or world_file(name)
        text = read_source(str(path))
        imported = import_text(text, str(path))
        bodies = sorted({b for b, _, _ in imported.placement.values() if b != "ground"})
        roles: list = []
        # a body's pose, or what of it varies (a planar import's are read from its
        # quantities)
        for b in bodies if imported.plane is None else ():
            for cand in ([b], [f"{b}.orientation"], [f"{b}.x", f"{b}.y", f"{b}.z"], []):
                try:
                    compile_text(text, str(path), Options(outputs=tuple(roles + cand)))
                except MbslError as err:
                    message = err.diagnostic.message
                    assert any(k in message for k in (
                        "fixed to the ground", "not a variable", "already an output")), message
                    continue
                roles += cand
                break
        system = compile_text(text, str(path), Options(outputs=tuple(roles)))
        _CACHE[name] = (imported, system)
    return _CACHE[name]


#: Imported, but CuikSuite wrote no equations for them (its .param does not parse).
NO_EQUATIONS = {"SingleJoint__universal"}

ACCEPTED = [n for n in NAMES if n not in REFUSED and n not in NO_EQUATIONS]


def test_universal_example_with_ranges_checks(mbslc):
    """SingleJoint/universal.world: a universal joint with both ranges, as two limits."""
    path = world_file("SingleJoint__universal")
    imported = import_text(read_source(str(path)), str(path))
    assert "limit j1_1 in" in imported.text and "limit j1_2 in" in imported.text
    code, out, err = mbslc("check", str(path))
    assert code == 0, err
    assert "(no redundant equation)" in out and "mobility (numerical): 2" in out, out


#: Corpus files (in a CuikSuite checkout only) whose universal joints' axes, computed in
#: the bodies' frames, are perpendicular only up to rounding (a dot product of 3e-17 and
#: 3e-16 as written): refused until the import wrote them exactly perpendicular.
ROUNDED_UNIVERSALS = ["DeltaManipulator/Delta_dynamics.world", "RobotHand/wafr_no_limits.world"]


@pytest.mark.parametrize("example", ROUNDED_UNIVERSALS)
def test_universal_axes_rounded_in_the_corpus_are_snapped(example, mbslc):
    from fractions import Fraction
    folder, stem = example.split("/")
    # only in a CuikSuite checkout (not in ../shared, which CI has): skipped without one,
    # in CI too; the snapping itself is tested on our own snippets in test_world_errors.py
    path = cuiksuite_path(f"cuik-world/{folder}__{stem}", example)
    if path is None:
        pytest.skip(f"needs CuikSuite's examples/{example}: set {CUIKSUITE_VAR} to a checkout")
    imported = import_text(read_source(str(path)), str(path))
    lines = [l for l in imported.text.splitlines() if l.startswith("universal ")]
    assert lines
    for line in lines:
        m = re.search(r" axes \(([^()]*)\), \(([^()]*)\)", line)
        a0, a1 = ([Fraction(x) for x in g.split(",")] for g in m.groups())
        assert sum(x * y for x, y in zip(a0, a1)) == 0, line
    assert any("perpendicular only up to rounding" in n.message for n in imported.notes)
    code, out, err = mbslc("check", str(path))
    assert code == 0, err
    assert "mobility (numerical):" in out


@pytest.mark.parametrize("name", ACCEPTED)
def test_cuiksuite_equations_hold_at_our_configurations(name):
    imported, system = ours(name)
    csys = NumericSystem.from_system(cuik_system(name))
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10, f"{name}: {len(configs)} assembled configurations"
    rng = np.random.default_rng(7)
    bases = _link_bases(world_file(name))
    dims = set()
    for q in configs:
        x, free = _fill(csys, _frames(num.names, imported, q, system), bases)
        filled = [n for i, n in enumerate(csys.names) if i not in free]
        assert any(n.endswith("_u_x") for n in filled), "no link variable was filled"
        y = _solve_rest(csys, x, free, rng)
        f = csys.F(y)
        worst = int(np.argmax(np.abs(f)))
        assert np.max(np.abs(f)) < 1e-9, (
            f"{name}: CuikSuite's equation {worst} is {f[worst]:.3g} at our configuration")
        assert np.all(y >= csys.lo - 1e-9) and np.all(y <= csys.hi + 1e-9), (
            f"{name}: outside CuikSuite's ranges: " + ", ".join(
                f"{csys.names[i]} = {y[i]:.6g} not in [{csys.lo[i]:.6g}, {csys.hi[i]:.6g}]"
                for i in range(csys.n) if not csys.lo[i] - 1e-9 <= y[i] <= csys.hi[i] + 1e-9))
        dims.add(csys.n - numeric_rank(csys.J(y)))
    assert len(dims) == 1, f"{name}: CuikSuite's dimension varies: {dims}"
    _CACHE[name + ":dim"] = dims.pop()


@pytest.mark.parametrize("name", ACCEPTED)
def test_check_mobility_is_cuiksuites_dimension(name, mbslc):
    if name + ":dim" not in _CACHE:
        test_cuiksuite_equations_hold_at_our_configurations(name)
    code, out, err = mbslc("check", str(world_file(name)))
    assert code == 0, err
    m = re.search(r"mobility \(numerical\): (\d+)", out)
    assert m, out
    assert int(m.group(1)) == _CACHE[name + ":dim"], out


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_refused_files_are_located_errors_naming_the_construct(name):
    path = world_file(name)
    construct, line = REFUSED[name]
    with pytest.raises(MbslError) as info:
        import_text(read_source(str(path)), str(path))
    d = info.value.diagnostic
    assert construct in d.message
    assert d.span is not None and d.span.file == str(path) and d.span.line == line


def _plane_agreement(sol_path: Path, system, sol_xy, our_xy, n_seeds=200):
    """Traced points of our system and CUIK's boxes, in the plane of the end effector:
    (share of our points within a box's reach, share of boxes near one of our points)."""
    from scipy.spatial import cKDTree
    from mbsl.frontend.sol import read_file
    from mbsl.trace import trace
    sol = read_file(str(sol_path))[0]
    lo, hi = sol.arrays()
    ix = [sol.names.index(n) for n in sol_xy]
    centres = (lo[:, ix] + hi[:, ix]) / 2
    reach = float(np.max(hi[:, ix] - lo[:, ix]))
    num = NumericSystem.from_system(system)
    result = trace(num, n_seeds=n_seeds, step=0.05, seed=0)
    pts = np.vstack(result.pieces)[:, [num.names.index(n) for n in our_xy]]
    d_ours, _ = cKDTree(centres).query(pts)
    d_boxes, _ = cKDTree(pts).query(centres)
    return float(np.mean(d_ours <= reach)), float(np.mean(d_boxes <= reach + 0.05)), reach


def test_3r_singular_set_is_cuiks():
    """WSSingularities/3R.world turns about -y: a planar import whose (x, y) are world
    (x, z), the report's (x, y); the real CUIK solver's boxes of three_r are the
    reference."""
    path = world_file("WSSingularities__3R")
    system = compile_text(read_source(str(path)), str(path),
                          Options(wrt=("end_effector.x", "end_effector.y")))
    assert system.wrt == ("end_effector_x", "end_effector_y")
    assert "\nplanar\n" in import_text(read_source(str(path)), str(path)).text
    ours_in, boxes_hit, reach = _plane_agreement(SOLUTIONS / "three_r.sol",
                                                 system, ("x", "y"),
                                                 ("end_effector_x", "end_effector_y"))
    assert ours_in >= 0.99 and boxes_hit >= 0.97, (ours_in, boxes_hit, reach)


def test_3r_wrong_plane_is_not_cuiks():
    """The comparison can fail: the report's (x, y) against end_effector's (y, x), what
    a plane with its axes the wrong way round would give."""
    path = world_file("WSSingularities__3R")
    system = compile_text(read_source(str(path)), str(path),
                          Options(wrt=("end_effector.x", "end_effector.y")))
    ours_in, boxes_hit, _ = _plane_agreement(SOLUTIONS / "three_r.sol",
                                             system, ("x", "y"),
                                             ("end_effector_y", "end_effector_x"), n_seeds=60)
    assert boxes_hit < 0.5


def test_3r_world_z_is_named_in_the_plane():
    """A CuikSuite user names world z (end_effector_r_z): the error says the plane's axes."""
    path = world_file("WSSingularities__3R")
    with pytest.raises(MbslError) as info:
        compile_text(read_source(str(path)), str(path),
                     Options(wrt=("end_effector.x", "end_effector.z")))
    d = info.value.diagnostic
    assert "'.z' in a planar mechanism" in d.message
    assert any("its x and y are world x and z" in n.message for n in d.notes)


def test_planar_parallel_is_the_planar_stewart():
    """WSSingularities/PlanarParallel.world (RPR legs: a revolute, a prismatic of range
    [l - d, l] and a revolute) is imported planar, and its workspace boundary wrt the end
    effector is the planar Stewart's: the real CUIK solver's boxes of planar_stewart (whose
    legs are this file's) against our traced set, both ways."""
    path = world_file("WSSingularities__PlanarParallel")
    text = read_source(str(path))
    imported = import_text(text, str(path))
    assert "\nplanar\n" in imported.text
    assert "prismatic j4: lower1(0, 0) -- upper1(0, 0) along (1, 0)" in imported.text
    system = compile_text(text, str(path), Options(wrt=("end_effector.x", "end_effector.y")))
    ours_in, boxes_hit, reach = _plane_agreement(SOLUTIONS / "planar_stewart.sol", system,
                                                 ("x", "y"),
                                                 ("end_effector_x", "end_effector_y"),
                                                 n_seeds=100)
    assert ours_in >= 0.99 and boxes_hit >= 0.97, (ours_in, boxes_hit, reach)
    ours_in, boxes_hit, _ = _plane_agreement(SOLUTIONS / "planar_stewart.sol", system,
                                             ("x", "y"), ("end_effector_y", "end_effector_x"),
                                             n_seeds=40)
    assert boxes_hit < 0.5  # the comparison can fail


@pytest.mark.parametrize("name", ["FourBars__FourBars", "FiveBars__FiveBars",
                                  "WSSingularities__PlanarParallel",
                                  "DoubleButterfly__DoubleButterfly"])
def test_planar_linkages_are_planar_with_no_redundant_equation(name, mbslc):
    """In space their parallel axes made them overconstrained; in the plane they are not."""
    assert "\nplanar\n" in import_text(read_source(str(world_file(name))),
                                       str(world_file(name))).text
    code, out, err = mbslc("check", str(world_file(name)))
    assert code == 0, err
    assert "(no redundant equation)" in out and "overconstrained" not in out + err, out


def test_import_writes_the_roles(mbslc, tmp_path):
    path = world_file("WSSingularities__3R")
    out = tmp_path / "3r.mbs"
    code, _, err = mbslc("import", str(path), "--wrt", "end_effector.x,end_effector.y",
                         "--outputs", "end_effector", "--inputs", "j1,j2", "-o", str(out))
    assert code == 0, err
    text = out.read_text()
    assert "point end_effector = link3(1, 0)" in text
    assert "\nsingular wrt end_effector.x, end_effector.y  # from the command line (--wrt)" \
        in text
    assert "\noutput end_effector  #" in text and "\ninput j1, j2  #" in text
    assert "limit j1 in [-1.0471975511965976, 1.0471975511965976]  # line 37" in text
    code, report, err = mbslc("check", str(out))
    assert code == 0, err
    assert "singular wrt (u): end_effector_x, end_effector_y" in report
    assert "inputs:    c_j1, s_j1, c_j2, s_j2" in report


def _own(text: str, tmp_path, name="m.world"):
    """A .world snippet of our own (not CuikSuite's), imported and compiled."""
    import textwrap
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    text = read_source(str(path))
    return import_text(text, str(path)), compile_text(text, str(path))


def _cuik_angle(r_a, n0, ref0, r_b, ref1):
    """CuikSuite's revolute angle: from R_A·ref0 to R_B·ref1 about R_A·n0."""
    n, a, b = r_a @ n0, r_a @ ref0, r_b @ ref1
    return float(np.arctan2(n @ np.cross(a, b), a @ b))


@pytest.mark.parametrize("axis, limit", [("(0,0,-1)", "[-1, -0.2]"), ("(0,0,1)", "[0.2, 1]")])
def test_planar_range_about_minus_z_has_cuiksuites_sign(tmp_path, axis, limit):
    """A planar import's angles turn about +z; a joint about -z has CuikSuite's angle minus
    ours, so its range [0.2, 1] is our [-1, -0.2]. At assembled configurations CuikSuite's
    angle (from the frames we give its links) lies in [0.2, 1] and covers it: with the
    sign left as it is, the angles would lie in [-1, -0.2]."""
    imported, system = _own(f"""
        [LINKS]
        base
        arm
        [JOINTS]
        revolute: base (0,0,0) +{axis} arm (0,0,0) +{axis} range [0.2, 1] +(1,0,0) +(1,0,0)
        """, tmp_path)
    assert imported.plane is not None and imported.plane.normal == [0.0, 0.0, 1.0]
    assert f"limit j1 in {limit}" in imported.text
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    n0 = np.array([float(v) for v in axis.strip("()").split(",")])
    thetas = []
    for q in configs:
        frames = _frames(num.names, imported, q, system)
        thetas.append(_cuik_angle(frames["base"][0], n0, np.array([1.0, 0, 0]),
                                  frames["arm"][0], np.array([1.0, 0, 0])))
    assert 0.2 - 1e-9 <= min(thetas) and max(thetas) <= 1 + 1e-9, thetas
    assert max(thetas) - min(thetas) > 0.3, thetas


def test_planar_import_sign_and_offset_of_a_range_about_minus_y(tmp_path):
    """A chain about -y (the plane x-z, angles about -y): the second joint's reference
    vectors are not parallel (an offset), and both joints' CuikSuite angles at our
    configurations lie in their ranges and reach both ends."""
    imported, system = _own("""
        [LINKS]
        base
        a
        b
        [JOINTS]
        revolute: base (0,1,0) (0,-1,0) a (0,1,0) (0,-1,0) range [-0.5, 0.3] +(1,0,0) +(1,0,0)
        revolute: a (2,1,0) (2,-1,0) b (0,1,0) (0,-1,0) range [0.1, 0.9] +(1,0,0) +(0,0,1)
        """, tmp_path)
    assert imported.plane is not None and "\nplanar\n" in imported.text
    assert "revolute j2: a(2, 0) -- b(0, 0)" in imported.text
    num, configs = assembled_configurations(system, count=10)
    lo = {"j1": [], "j2": []}
    for q in configs:
        f = _frames(num.names, imported, q, system)
        n = np.array([0, -1.0, 0])
        lo["j1"].append(_cuik_angle(f["base"][0], n, np.array([1.0, 0, 0]), f["a"][0],
                                    np.array([1.0, 0, 0])))
        lo["j2"].append(_cuik_angle(f["a"][0], n, np.array([1.0, 0, 0]), f["b"][0],
                                    np.array([0, 0, 1.0])))
        # the joints' points coincide in the world
        ra, oa = f["a"]
        rb, ob = f["b"]
        assert np.allclose(oa + ra @ [2, 1, 0], ob + rb @ [0, 1, 0], atol=1e-9)
    for name, (a, b) in (("j1", (-0.5, 0.3)), ("j2", (0.1, 0.9))):
        got = lo[name]
        assert a - 1e-9 <= min(got) and max(got) <= b + 1e-9, (name, got)
        assert max(got) - min(got) > 0.3 * (b - a), (name, got)


def test_parallel_axes_with_a_slide_along_them_stay_spatial(tmp_path):
    """Not planar: a prismatic joint along the common axis moves a body out of the plane."""
    imported, _ = _own("""
        [LINKS]
        base
        a
        b
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1)
        prismatic: a (1,0,0) (1,0,1) b (0,0,0) (0,0,1) range [0, 1]
        """, tmp_path)
    assert imported.plane is None and "\nspatial\n" in imported.text
    imported, _ = _own("""
        [LINKS]
        base
        a
        b
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1)
        revolute: a (1,0,0) (2,0,0) b (0,0,0) (1,0,0)
        """, tmp_path, "n.world")
    assert imported.plane is None and "\nspatial\n" in imported.text


def _ring(k: int, bond: float, angle: float) -> str:
    """A ring of k atoms (our own, as CuikSuite's cycloalkanes are written): each atom's
    frame has the bond to the next along x and the bond to the previous at 'angle' from
    it, in the x-y plane; each bond a revolute joint about itself. Drawn flat, with every
    frame the world's, so no loop closes in the file's own pose."""
    links = "\n".join(f"a{i}" for i in range(1, k + 1))
    c, s = bond * math.cos(angle), bond * math.sin(angle)
    joints = "\n".join(
        f"revolute: a{i} ({bond},0,0) (0,0,0) a{i % k + 1} (0,0,0) ({c},{s},0)"
        for i in range(1, k + 1))
    return f"[LINKS]\n{links}\n[JOINTS]\n{joints}\n"


def test_a_ring_drawn_open_is_assembled(tmp_path):
    """A 7-ring whose file pose does not close: its frames are taken at an assembled
    configuration, which the import finds. Then check finds 10 configurations, no
    redundant equation, mobility 1 (7 joints, a loop of 6 constraints), and at each the
    atoms keep the file's bonds and bond angles."""
    path = tmp_path / "ring.world"
    path.write_text(_ring(7, 1.5, 1.9))
    text = read_source(str(path))
    imported = import_text(text, str(path))
    assert "does not close the loops of its joints\n# at line 16:" in imported.text
    assert imported.plane is None
    system = compile_text(text, str(path))
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    for q in configs:
        rank = numeric_rank(num.J(q))
        assert rank == len(system.equations) and num.n - rank == 1
    # joint k sits at atom k + 1: bonds of 1.5 and, at every atom, the angle 1.9 between
    # its bonds (what the file's axes say: the previous atom lies along the joint's axis,
    # which is at 1.9 from the atom's x in its frame; a flipped axis would give π - 1.9)
    import sympy
    at = [end for _, _, end, _ in system.mechanism.drawing["joints"]]
    f = sympy.lambdify([sympy.Symbol(n) for n in num.names],
                       [list(p) for p in at], modules="numpy")
    for q in configs:
        atoms = np.array(f(*q), dtype=float)
        for k in range(7):
            b1, b2 = atoms[k - 1] - atoms[k], atoms[(k + 1) % 7] - atoms[k]
            assert abs(np.linalg.norm(b1) - 1.5) < 1e-9
            cos = b1 @ b2 / (np.linalg.norm(b1) * np.linalg.norm(b2))
            assert abs(np.arccos(cos) - 1.9) < 1e-7, np.arccos(cos)


def test_a_ring_that_cannot_close_is_a_located_error(tmp_path):
    """A 3-ring with bond angles 0.8: its three bond directions would be unit vectors with
    pairwise dot products -cos(0.8) < -1/2, which do not exist (|x1 + x2 + x3|² would be
    negative): no orientation closes it, and the error names the closing joint."""
    path = tmp_path / "ring.world"
    path.write_text(_ring(3, 1.0, 0.8))
    with pytest.raises(MbslError) as info:
        import_text(read_source(str(path)), str(path))
    d = info.value.diagnostic
    assert "closes a loop that cannot close" in d.message and d.span.line == 8, d.message


def test_a_limit_on_a_loop_closing_joint(tmp_path):
    """A planar four-bar (our own) with a range on the joint that closes its loop: the joint
    is named 'as (c, s)' so its angle is a variable, and at assembled configurations
    CuikSuite's angle lies in the range and covers much of it."""
    imported, system = _own("""
        [LINKS]
        base
        crank
        coupler
        rocker
        [JOINTS]
        revolute: base (0,0,0) (0,0,1) crank (0,0,0) (0,0,1)
        revolute: crank (1,0,0) (1,0,1) coupler (0,0,0) (0,0,1)
        revolute: coupler (3,0,0) (3,0,1) rocker (2.5,0,0) (2.5,0,1)
                  range [0.5, 2.5] +(1,0,0) +(1,0,0)
        revolute: base (3,0,0) (3,0,1) rocker (0,0,0) (0,0,1)
        """, tmp_path)
    assert "revolute j3: coupler(3, 0) -- rocker(2.5, 0) as (c_j3, s_j3)" in imported.text
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    got = []
    for q in configs:
        f = _frames(num.names, imported, q, system)
        got.append(_cuik_angle(f["coupler"][0], np.array([0, 0, 1.0]), np.array([1.0, 0, 0]),
                               f["rocker"][0], np.array([1.0, 0, 0])))
    assert 0.5 - 1e-9 <= min(got) and max(got) <= 2.5 + 1e-9, got
    assert max(got) - min(got) > 0.5, got


@pytest.mark.parametrize("axis, refs", [("(0,0,1)", "+(1,0,0) +(1,0,0)"),
                                        ("(0,0,-1)", "+(0,1,0) +(1,0,0)")])
def test_a_range_of_one_value_holds_the_joint_still(tmp_path, axis, refs):
    """A revolute joint whose range is one value (CuikSuite: the cosine off the centre in
    [1, 1]) is a fix joint at that angle: at our configurations the second link is at
    CuikSuite's angle 0.3 from the first (from R_a·r0 to R_b·r1 about R_a·n0), the joint's
    points coincide, and the mechanism keeps the first joint's one freedom."""
    imported, system = _own(f"""
        [LINKS]
        base
        a
        b
        [JOINTS]
        revolute: base (0,0,0) +{axis} a (0,0,0) +{axis}
        revolute: a (2,0,0) +{axis} b (0,0,0) +{axis}
                  range [0.3, 0.3] {refs}
        """, tmp_path)
    assert "\nbody b" not in imported.text
    assert any("holds this joint still" in n.message for n in imported.notes)
    num, configs = assembled_configurations(system, count=5)
    assert len(configs) == 5 and num.n - numeric_rank(num.J(configs[0])) == 1
    n = np.array(eval(axis), dtype=float)
    r0, r1 = (np.array(eval(r.strip("+")), dtype=float) for r in refs.split())
    for q in configs:
        f = _frames(num.names, imported, q, system)
        (ra, oa), (rb, ob) = f["a"], f["b"]
        assert abs(_cuik_angle(ra, n, r0, rb, r1) - 0.3) < 1e-9
        assert np.allclose(oa + ra @ [2, 0, 0], ob, atol=1e-9)
        assert np.allclose(ra @ n, rb @ n, atol=1e-9)


@pytest.mark.parametrize("r0, range2, r1", [((0, 0, 1), (0.2, 1.2), (0, 0, 1)),
                                            ((0, 1, 0), (-1.0, 0.3), (1, 0, 0))])
def test_universal_ranges_are_cuiksuites(tmp_path, r0, range2, r1):
    """A universal joint's two ranges (our own snippet, asymmetric ranges, references at an
    angle to the other axis), checked against CuikSuite's own construction (joint.c): each
    range centred, the first reference turned about the first axis by its centre c1, the
    second about the second axis by minus c2, then cos(R_B·n1, R_A·r0') >= cos(h1) and
    cos(R_A·n0, R_B·r1') >= cos(h2). At our assembled configurations both hold, and both
    angles sweep most of their ranges (so the limits are neither too wide nor too narrow:
    a sign of an offset turned the wrong way moves the set off the range)."""
    from mbsl.frontend.urdf import _axis_rotation
    path = tmp_path / "u.world"
    path.write_text("[LINKS]\nbase\narm\n[JOINTS]\n"
                    "universal: base (0,0,0) (1,0,0) arm (0,0,0) (0,1,0)\n"
                    f"  range [-0.4, 0.9] +{r0} [{range2[0]}, {range2[1]}] +{r1}\n")
    imported, system = ours(f"universal {r0} {range2} {r1}", path)
    assert "limit j1_1 in" in imported.text and "limit j1_2 in" in imported.text
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    r0, r1 = np.array(r0, dtype=float), np.array(r1, dtype=float)
    n0, n1 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    ranges = [(-0.4, 0.9), range2]
    (c1, h1), (c2, h2) = (((lo + hi) / 2, (hi - lo) / 2) for lo, hi in ranges)
    r0c = np.array(_axis_rotation(list(n0), c1)) @ r0
    r1c = np.array(_axis_rotation(list(n1), -c2)) @ r1
    seen = [[], []]
    for q in configs:
        f = _frames(num.names, imported, q, system)
        (ra, _), (rb, _) = f["base"], f["arm"]
        cos0 = (rb @ n1) @ (ra @ r0c)
        cos1 = (ra @ n0) @ (rb @ r1c)
        assert cos0 >= np.cos(h1) - 1e-9 and cos1 >= np.cos(h2) - 1e-9, (cos0, cos1)
        seen[0].append(np.arccos(min(1.0, cos0)))
        seen[1].append(np.arccos(min(1.0, cos1)))
    # the angles off each range's centre reach well across its half-width
    assert max(seen[0]) > 0.6 * h1 and max(seen[1]) > 0.6 * h2, seen


@pytest.mark.parametrize("range1, range2", [((0.7, 0.7), (-1.0, 0.3)), ((-0.4, 0.9), (0.5, 0.5))])
def test_a_universal_range_of_one_value_holds_that_angle_still(tmp_path, range1, range2, mbslc):
    """A universal joint with a range of one value (the IJRR hands' palms): CuikSuite's
    construction (joint.c, as in the test above) with a half-width 0 holds R_B·n1 on
    R_A·Rot(n0, c1)·r0 (or R_A·n0 on R_B·Rot(n1, -c2)·r1): a revolute joint about the other
    axis. At our configurations that cosine is 1, the other stays in its range and sweeps
    it, and check finds 1 freedom."""
    from mbsl.frontend.urdf import _axis_rotation
    path = tmp_path / "u.world"
    path.write_text("[LINKS]\nbase\narm\n[JOINTS]\n"
                    "universal: base (0,0,0) (1,0,0) arm (0,0,0) (0,1,0)\n"
                    f"  range [{range1[0]}, {range1[1]}] +(0,0,1) [{range2[0]}, {range2[1]}] "
                    "+(1,0,0)\n")
    imported, system = ours(f"universal held {range1} {range2}", path)
    assert "universal " not in imported.text and "revolute j1:" in imported.text
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    r0, r1 = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    n0, n1 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    (c1, h1), (c2, h2) = (((lo + hi) / 2, (hi - lo) / 2) for lo, hi in (range1, range2))
    r0c = np.array(_axis_rotation(list(n0), c1)) @ r0
    r1c = np.array(_axis_rotation(list(n1), -c2)) @ r1
    seen = []
    for q in configs:
        f = _frames(num.names, imported, q, system)
        (ra, _), (rb, _) = f["base"], f["arm"]
        cos0 = (rb @ n1) @ (ra @ r0c)
        cos1 = (ra @ n0) @ (rb @ r1c)
        held, free, h = (cos0, cos1, h2) if h1 == 0 else (cos1, cos0, h1)
        assert abs(held - 1) < 1e-9, (cos0, cos1)
        assert free >= np.cos(h) - 1e-9, (cos0, cos1)
        seen.append(np.arccos(min(1.0, free)))
    assert max(seen) > 0.6 * h, seen
    code, out, err = mbslc("check", str(path))
    assert code == 0, err
    assert "mobility (numerical): 1" in out, out


def test_spherical_range_is_a_cone(tmp_path):
    """A spherical joint's range α (our own snippet): CuikSuite bounds the cosine of the
    angle between the two references by cos α (joint.c). At our configurations the angle
    is at most α and comes close to it; Φ has no redundant equation (the cosine's upper
    bound 2 is never active)."""
    path = tmp_path / "s.world"
    path.write_text("[LINKS]\nbase\narm\n[JOINTS]\n"
                    "spherical: base (0,0,0) arm (1,0,0) range [0.7] +(0,0,2) +(0,1,1)\n")
    imported, system = ours("spherical cone", path)
    assert "limit cos_j1 in [0.7648421872844885, 2]" in imported.text
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    angles = []
    for q in configs:
        assert numeric_rank(num.J(q)) == len(system.equations)
        f = _frames(num.names, imported, q, system)
        u = f["base"][0] @ np.array([0, 0, 1.0])
        v = f["arm"][0] @ (np.array([0, 1.0, 1.0]) / np.sqrt(2))
        angles.append(np.arccos(np.clip(u @ v, -1, 1)))
    assert max(angles) <= 0.7 + 1e-9 and max(angles) > 0.5, angles
