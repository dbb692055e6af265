"""The targets on mechanism files (bodies, points, joints): the mbs target's
equation-level equivalent, the json target's mechanism, the LaTeX report's
tables and origins, the python module at assembled configurations."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import sympy

from conftest import EXAMPLES, compile_example
from mbsl.driver import compile_file, compile_text
from mbsl.targets import TARGETS, TargetOptions, prepare, render

MECHANISM_EXAMPLES = sorted(p.stem for p in EXAMPLES.glob("*.mbs")
                            if re.search(r"^\s*(planar|spatial)\b", p.read_text(), re.M))
PLANAR_EXAMPLES = sorted(p.stem for p in EXAMPLES.glob("*.mbs")
                         if re.search(r"^\s*planar\b", p.read_text(), re.M))

# a four-bar whose joint variables sit between moving bodies: input j2 defines the
# coupler's angle through j2 (no circle for the coupler)
FOUR_BAR_J2 = """\
mechanism four_bar_j2
planar
const a = 1, b = 3, c = 2.5, d = 3
body crank, coupler, rocker
revolute j1: ground(0, 0) -- crank(0, 0)
revolute j2: crank(a, 0) -- coupler(0, 0)
revolute j3: coupler(b, 0) -- rocker(c, 0)
revolute j4: ground(d, 0) -- rocker(0, 0)
limit j3 in [-2*pi/3, 2*pi/3]
input j2
output j4
singular wrt outputs
"""

# output j3 defines the rocker's angle through j3; input j4 then closes on a rocker
# already oriented: j4's cosine and sine are defined (no circle), and its limit is one
# over an angle that cannot be declared with 'angle'
FOUR_BAR_LOOP = """\
mechanism four_bar_loop
planar
const a = 1, b = 3, c = 2.5, d = 3
body crank, coupler, rocker
revolute j1: ground(0, 0) -- crank(0, 0)
revolute j2: crank(a, 0) -- coupler(0, 0)
revolute j3: coupler(b, 0) -- rocker(c, 0)
revolute j4: ground(d, 0) -- rocker(0, 0)
limit j4 in [pi/6, 5*pi/6]
limit stroke_j2: j2 in [-2*pi/3, 2*pi/3]
input j4
output j3
singular wrt outputs
"""

# a distance limit on a point's coordinate, a bound, a slider, a section on a coordinate
SLIDER_EXTRAS = """\
mechanism slider_extras
planar
const r = 1, L = 3
body crank, conrod, slider
revolute th: ground(0, 0) -- crank(0, 0)
revolute pin: crank(r, 0) -- conrod(0, 0)
revolute wrist: conrod(L, 0) -- slider(0, 0)
prismatic s: ground(0, 0) -- slider(0, 0) along (1, 0)
point M = conrod(L/2, 0)
limit s in [2.5, 4.5]
limit M.y in [-0.4, 0.4]
input th
output M
singular wrt outputs
section M.x = 2
"""

EXTRA = {"four_bar_j2": FOUR_BAR_J2, "four_bar_loop": FOUR_BAR_LOOP,
         "slider_extras": SLIDER_EXTRAS}


def system_of(name: str):
    if name in EXTRA:
        return compile_text(EXTRA[name], f"{name}.mbs")
    return compile_example(name)


def test_the_examples_are_found():
    assert {"three_r_joints", "planar_stewart_legs", "four_bar", "five_bar_joints",
            "slider_crank_joints", "three_rrr"} <= set(PLANAR_EXAMPLES)
    assert set(PLANAR_EXAMPLES) < set(MECHANISM_EXAMPLES)


# ---------------------------------------------------------------- mbs target
def _code_lines(cuik: str) -> list[str]:
    """The cuik text without its comments: what CUIK reads."""
    out = []
    for line in cuik.splitlines():
        line = line.split("%")[0].rstrip()
        if line:
            out.append(line)
    return out


def _equation_level(system, tmp_path, name):
    text = render(system, "mbs", TargetOptions(source_name=f"{name}.mbs"))
    path = tmp_path / f"{name}_eqs.mbs"
    path.write_text(text, encoding="utf-8")
    return text, compile_file(str(path))


@pytest.mark.parametrize("name", MECHANISM_EXAMPLES)
def test_mbs_equation_level_compiles_to_the_same_cuik(name, tmp_path):
    """compile -> mbs -> compile: the same CUIK input, line for line (comments aside)."""
    system = compile_example(name)
    text, again = _equation_level(system, tmp_path, name)
    assert not re.search(r"^\s*(planar|body|revolute|prismatic|leg|point)\b", text, re.M)
    assert "\neq " in text
    assert _code_lines(render(system, "cuik")) == _code_lines(render(again, "cuik"))
    _assert_same_system(system, again)


def _canonical(system):
    """The system as sets: exact ranges, Φ's polynomials, the rank conditions with each
    multiplier named after its row's polynomial (so the order of Φ does not matter)."""
    rank = system.rank
    n_phi = rank.n_phi if rank else len(system.equations)
    phi = [sympy.expand(e.expr) for e in system.equations[:n_phi]]
    key = {}
    if rank:
        for name, row in rank.multipliers:
            key[sympy.Symbol(name)] = sympy.Symbol(f"xi[{sympy.srepr(phi[row])}]")
    rest = [sympy.srepr(sympy.expand(e.expr.xreplace(key))) for e in system.equations[n_phi:]]
    variables = sorted((v.name, sympy.srepr(sympy.nsimplify(v.lo)), sympy.srepr(
        sympy.nsimplify(v.hi))) for v in system.variables if v.kind != "multiplier")
    return {
        "constants": sorted((c.name, sympy.srepr(c.value)) for c in system.constants),
        "variables": variables,
        "phi": sorted(sympy.srepr(p) for p in phi),
        "rest": sorted(rest),
        "z": sorted(rank.z) if rank else None,
        "wrt": sorted(system.wrt) if system.wrt is not None else None,
        "multiplier_rows": sorted(sympy.srepr(phi[r]) for _, r in rank.multipliers)
        if rank else None,
        "outputs": list(system.outputs), "inputs": list(system.inputs),
        "dimension": system.expected_dimension,
    }


def _assert_same_system(a, b):
    ca, cb = _canonical(a), _canonical(b)
    for k in ca:
        assert ca[k] == cb[k], k


@pytest.mark.parametrize("name", sorted(EXTRA))
def test_mbs_equation_level_of_joint_variables_gives_the_same_system(name, tmp_path):
    """Joint angles between moving bodies, defined angles (no circle), a limit over one,
    a distance limit on a coordinate, a section: the same system up to order."""
    system = system_of(name)
    text, again = _equation_level(system, tmp_path, name)
    _assert_same_system(system, again)
    if name == "four_bar_loop":
        # j4's cosine and sine have no circle: declared as variables, not as an angle
        assert "var c_j4 in [-1, 1]" in text and "angle j4" not in text
        assert "var c_rocker in [-1, 1]" in text
        # its limit is written out; the other limit stays a statement, with its label
        assert "written out" in text and "eq -s_j4 + cr_lim1 = 0" in text
        assert "limit stroke_j2: coupler - j1 in [-2*pi/3, 2*pi/3] as (cr_stroke_j2, " \
               "t_stroke_j2)" in text
        assert sum(1 for e in again.equations if e.kind == "circle") == 3
    if name == "four_bar_j2":
        assert "angle j2" in text and "var c_coupler in [-1, 1]" in text
        # j3 = j4 - coupler, and the coupler has no circle: the limit is written out
        assert "eq -c_coupler*c_j4 - s_coupler*s_j4 + cr_lim1 = 0" in text
        assert "\nlimit " not in text
    if name == "slider_extras":
        assert "limit M_y in [-0.4, 0.4] as (c_M_y, s_M_y)" in text
        assert "section M_x - 2 = 0" in text
        assert any(e.kind == "section" for e in again.equations)


def test_mbs_angle_section_keeps_the_half_range(tmp_path):
    """'section platform.angle = 0' halves c_platform's range; printed as 'section
    platform = 0' on the declared angle, it halves it again."""
    system = compile_example("three_rrr")
    assert system.variable("c_platform").lo == 0
    text, again = _equation_level(system, tmp_path, "three_rrr")
    assert "angle platform" in text and "section platform = 0" in text
    assert again.variable("c_platform").lo == 0 and again.variable("c_platform").hi == 1


def test_mbs_limits_are_relative_angle_limits():
    text = render(compile_example("three_r_joints"), "mbs")
    assert "limit j1 in [-pi/3, pi/3] as (cr_lim1, t_lim1)" in text
    assert "limit link2 - j1 in [-pi/3, pi/3] as (cr_lim2, t_lim2)" in text
    assert "limit link3 - link2 in [-pi/3, pi/3] as (cr_lim3, t_lim3)" in text
    assert "output P_x, P_y" in text and "singular wrt P_x, P_y" in text
    # the origins are said: where each equation came from
    assert "# position of point P (line 15)" in text


def test_mbs_golden(golden):
    golden("mbs/three_r_joints.mbs",
           render(compile_example("three_r_joints"), "mbs",
                  TargetOptions(source_name="three_r_joints.mbs")))


def test_mbs_simplified_mechanism_prints_flat_and_compiles_back(tmp_path):
    from mbsl.passes import Options
    system = compile_file(str(EXAMPLES / "planar_stewart_legs.mbs"), Options(simplify=True))
    assert system.eliminated
    text = render(system, "mbs")
    path = tmp_path / "flat.mbs"
    path.write_text(text, encoding="utf-8")
    again = compile_file(str(path))
    assert _code_lines(render(system, "cuik")) == _code_lines(render(again, "cuik"))


# ---------------------------------------------------------------- json target
def test_json_carries_the_four_bar():
    text = render(compile_example("four_bar"), "json")
    assert text == render(compile_example("four_bar"), "json")  # deterministic
    data = json.loads(text)
    mech = data["mechanism"]
    assert mech["geometry"] == "planar"
    assert [b["name"] for b in mech["bodies"]] == ["ground", "crank", "coupler", "rocker"]
    assert not any(b["floating"] for b in mech["bodies"])
    joints = {j["name"]: j for j in mech["joints"]}
    assert list(joints) == ["j1", "j2", "j3", "j4"]
    assert all(j["kind"] == "revolute" for j in joints.values())
    assert joints["j3"]["role"] == "closure" and mech["closures"] == ["j3"]
    assert {j for j, v in joints.items() if v["role"] == "tree"} == {"j1", "j2", "j4"}
    assert joints["j2"]["first"] == {"body": "crank", "coords": ["a", "0"], "point": None}
    assert joints["j3"]["second"] == {"body": "rocker", "coords": ["c", "0"], "point": None}
    assert joints["j1"]["variables"] == ["c_j1", "s_j1"]
    assert joints["j4"]["variables"] == ["c_j4", "s_j4"]
    assert joints["j2"]["variables"] == [] and joints["j2"]["value"] == "coupler - j1"
    assert {(e["joint"], e["parent"], e["child"]) for e in mech["tree"]} == {
        ("j1", "ground", "crank"), ("j2", "crank", "coupler"), ("j4", "ground", "rocker")}
    q = mech["quantities"]
    assert q["j4"] == {"kind": "angle", "expr": "j4", "variables": ["c_j4", "s_j4"]}
    assert q["coupler.x"]["kind"] == "coord" and q["coupler.x"]["expr"] == "a*c_j1"
    assert q["rocker.angle"]["variables"] == ["c_j4", "s_j4"]
    assert mech["mobility"]["grubler"] == 1
    assert [a["name"] for a in data["angles"]] == ["j1", "coupler", "j4"]


def test_json_points_and_options():
    mech = json.loads(render(compile_example("slider_crank_joints"), "json"))["mechanism"]
    joints = {j["name"]: j for j in mech["joints"]}
    assert joints["s"]["kind"] == "prismatic" and joints["s"]["options"] == {"along": ["1", "0"]}
    assert joints["s"]["variables"] == ["s"]
    legs = json.loads(render(compile_example("planar_stewart_legs"), "json"))["mechanism"]
    platform = next(b for b in legs["bodies"] if b["name"] == "platform")
    assert platform["floating"] and platform["parent_joint"] is None
    points = {p["name"]: p for p in legs["points"]}
    assert points["B3"] == {**points["B3"], "body": "platform", "coords": ["1", "0"]}
    assert points["P"]["variables"] == ["P_x", "P_y"]
    assert points["A1"]["variables"] == [] and points["A1"]["world"] == {"x": "-1", "y": "0"}


def test_json_gives_a_turned_bodys_rotation_as_its_frame():
    """The elbow's forearm has no frame variables (its frame is the base's turned about
    y by its absolute angle): "rotation" is that matrix, Rot(z, j1)·Rot(y, fore), here
    evaluated at a configuration and compared with numpy's rotations."""
    mech = json.loads(render(compile_example("elbow_arm"), "json"))["mechanism"]
    bodies = {b["name"]: b for b in mech["bodies"]}
    assert bodies["fore"]["orientation"] is None and "rotation" not in bodies["ground"]
    j1, fore = 0.7, -1.1
    values = {"c_j1": np.cos(j1), "s_j1": np.sin(j1), "c_fore": np.cos(fore),
              "s_fore": np.sin(fore)}
    got = np.array([[float(sympy.sympify(e).subs(values)) for e in row]
                    for row in bodies["fore"]["rotation"]])
    rz = np.array([[np.cos(j1), -np.sin(j1), 0], [np.sin(j1), np.cos(j1), 0], [0, 0, 1]])
    ry = np.array([[np.cos(fore), 0, np.sin(fore)], [0, 1, 0], [-np.sin(fore), 0, np.cos(fore)]])
    assert np.allclose(got, rz @ ry)
    # a floating body's frame is its own nine variables
    platform = next(b for b in json.loads(render(compile_example("gough_stewart"), "json"))
                    ["mechanism"]["bodies"] if b["name"] == "platform")
    assert platform["rotation"] == [[f"platform_{c}{a}" for c in "uvw"] for a in "xyz"]


def test_json_of_an_equation_file_has_no_mechanism():
    assert json.loads(render(compile_example("three_r"), "json"))["mechanism"] is None


# ---------------------------------------------------------------- lowering fixes
def test_distance_limit_on_a_coordinate_limits_its_variable():
    """'limit P.x in [..]' limits the emitted variable P_x (it was the name 'P.x', a symbol
    of no variable: the cuik target crashed)."""
    text = (EXAMPLES / "three_r_joints.mbs").read_text() + "limit P.x in [1, 6]\n"
    system = compile_text(text, "px.mbs")
    lim = system.limits[-1]
    assert lim.kind == "distance" and lim.variable == "P_x"
    defining = [e for e in system.equations if e.kind == "limit_def"][-1]
    assert defining.expr == sympy.expand(sympy.Symbol("P_x") - sympy.Rational(7, 2)
                                         - sympy.Rational(5, 2) * sympy.Symbol("s_P_x"))
    assert "P_x - 2.5*s_P_x - 3.5 = 0;" in render(system, "cuik")


def test_circles_follow_the_variables():
    """An angle created for a joint variable (j2) gets its circle where its variables are,
    as the declarations of a file of equations would put it."""
    system = compile_text(FOUR_BAR_J2, "fb.mbs")
    order = [v.name for v in system.variables if v.kind == "cos"]
    circles = [next(s.name for s in e.expr.free_symbols if s.name.startswith("c_"))
               for e in system.equations if e.kind == "circle"]
    assert circles == [c for c in order if c != "c_coupler"]  # the coupler's is defined
    assert order.index("c_j2") > order.index("c_j4")


def test_origins_of_defined_angles_read_as_relations():
    system = compile_text(FOUR_BAR_LOOP, "fb.mbs")
    where = [e.origin.description for e in system.equations if e.origin.kind == "mechanism"]
    assert "angle of body rocker through revolute j3: angle(rocker) = angle(coupler) + j3" \
        in where
    assert "angle of revolute j4: j4 = angle(rocker)" in where
    assert "closure of revolute j3" in where
    cuik = render(system, "cuik")
    assert "% angle of revolute j1 = angle of body crank (line 5)" in cuik


# ---------------------------------------------------------------- latex target
def latex(system, fragment=False, source="test.mbs"):
    return render(system, "latex", TargetOptions(fragment=fragment, source_name=source))


def joint_chain(n: int) -> str:
    """An n-link planar chain given by its joints, every joint limited."""
    lines = [f"mechanism chain_joints{n}", "planar",
             "const " + ", ".join(f"l{i} = 1" for i in range(1, n + 1)),
             "body " + ", ".join(f"link{i}" for i in range(1, n + 1)),
             "revolute j1: ground(0, 0) -- link1(0, 0)"]
    lines += [f"revolute j{i}: link{i - 1}(l{i - 1}, 0) -- link{i}(0, 0)" for i in range(2, n + 1)]
    lines += [f"point tip = link{n}(l{n}, 0)"]
    lines += [f"limit j{i} in [-2*pi/3, 2*pi/3]" for i in range(1, n + 1)]
    lines += ["output tip", "singular wrt outputs"]
    return "\n".join(lines) + "\n"


def test_latex_tables_of_three_r_joints():
    text = latex(compile_example("three_r_joints"))
    head, _, rest = text.partition(r"\section{The mechanism: bodies, points and joints}")
    assert rest, "no mechanism section"
    tables, _, phi = rest.partition(r"\section{Kinematic constraints $\Phi(q) = 0$}")
    assert phi, "the mechanism section comes before Phi"
    # bodies: kind, orientation variables, how the origin is placed
    assert (r"\texttt{link2} & moving & $\mathit{c\_link2}$, $\mathit{s\_link2}$ (angle "
            r"$\mathit{link}_{2}$) & through \texttt{j2} from \texttt{link1} & 11 \\") in tables
    # points: coordinates in the body frame, constants symbolic
    assert r"\texttt{P} & \texttt{link3} & ($l_{3}$, $0$) & $\mathit{P\_x}$, $\mathit{P\_y}$" \
        in tables
    # joints: ends, variables, tree
    assert (r"\texttt{j2}, revolute & \texttt{link1} ($l_{1}$, $0$) -- \texttt{link2} ($0$, $0$)"
            r" & none; angle $\mathit{link}_{2} - j_{1}$ & tree: \texttt{link1} $\to$ "
            r"\texttt{link2} & 13 \\") in tables
    assert (r"\texttt{j1}, revolute & \texttt{ground} ($0$, $0$) -- \texttt{link1} ($0$, $0$)"
            r" & $\mathit{c\_j1}$, $\mathit{s\_j1}$") in tables
    assert r"Spanning tree: \texttt{j1}, \texttt{j2}, \texttt{j3}; no loop." in tables
    assert r"3$\times$3 (bodies) - 2$\times$3 (revolute) = 3" in tables
    # Phi's rows say where they come from
    assert "rows 1--2: position of point P, line 15" in phi
    assert "the circles $c^2 + s^2 = 1$ of the angles of the bodies and joints" in phi
    assert r"\texttt{eq} statements" not in phi


def test_latex_origins_of_every_mechanism_equation():
    """In the listed form (more than 16 rows), every kinematic group is headed by its
    origin: the joint (closure, leg) or the point it comes from, with its line."""
    system = compile_text(joint_chain(12), "chain.mbs")
    text = latex(system)
    assert "Position of point tip, line 17:" in text
    legs = latex(compile_example("planar_stewart_legs"))
    for k, line in ((1, 12), (2, 13), (3, 14)):
        assert f"Leg l{k}: \\textbar{{}}A{k} - B{k}\\textbar{{}} = l{k}, line {line}:" in legs
    rrr = latex(compile_example("three_rrr"))
    assert "Closure of revolute p2, line 15:" in rrr and "Closure of revolute p3, line 18:" in rrr
    assert "Kinematic equation" not in rrr


def test_latex_sections_are_labelled_and_not_in_phi():
    system = compile_example("three_rrr")
    text = latex(system)
    n_phi = system.rank.n_phi
    assert n_phi == 13 and system.n_equations == 25
    assert "25 equations (13 + 10 + 1 + 1)" in text
    assert r"$n_u + n_e' - n_e - 1 - n_s = 6 + 10 - 13 - 1 - 1 = 1$" in text
    section = text.partition("\nSection: appended after the rank conditions")[2]
    assert section, "no section paragraph"
    assert r"\texttt{section platform.angle = 0}, line 23:" in section
    assert r"\mathit{s\_platform} = 0 \tag{25}" in section
    rank_block = text.partition("Rank conditions $d\\Phi_z^T\\xi = 0$")[2].partition(
        "\nSection:")[0]
    assert r"\tag{25}" not in rank_block


def test_latex_section_without_rank_conditions(tmp_path):
    text = (EXAMPLES / "three_rrr.mbs").read_text().replace("singular wrt inputs",
                                                            "singular wrt none")
    system = compile_text(text, "rrr_none.mbs")
    out = latex(system)
    assert "n_q - n_e - n_s = 16 - 13 - 1 = 2" in out
    assert "\nSection: appended after $\\Phi$" in out


def test_latex_orientation_of_a_spatial_frame_without_variables():
    """A spatial arm turning from the ground has no frame variables: it turns through its
    joint (not 'fixed')."""
    text = latex(compile_example("rotary_delta"))
    assert (r"\texttt{arm1} & moving & turns through \texttt{q1} from \texttt{ground} "
            r"($\mathit{c\_q1}$, $\mathit{s\_q1}$)") in text
    assert r"\texttt{platform} & floating, translating & the ground's (translating)" in text


def test_latex_golden_mechanisms_exist():
    from conftest import GOLDEN
    for name in ("three_r_joints", "planar_stewart_legs"):
        assert (GOLDEN / "latex" / f"{name}.tex").is_file()


@pytest.mark.parametrize("which", ["three_rrr", "five_bar_joints", "chain"])
def test_pdflatex_mechanism_fragments(which, tmp_path):
    from test_target_latex import WRAPPER, compile_pdf
    system = (compile_text(joint_chain(30), "chain.mbs") if which == "chain"
              else compile_example(which))
    compile_pdf(tmp_path, "paper", WRAPPER, {"body.tex": latex(system, fragment=True)})


def test_pdflatex_mechanism_chain(tmp_path):
    from test_target_latex import compile_pdf
    system = compile_text(joint_chain(30), "chain.mbs")
    compile_pdf(tmp_path, "chain", latex(system, source="chain.mbs"))


# ---------------------------------------------------------------- python target
def _circles(c1, r1, c2, r2, upper=True):
    """An intersection point of two circles (the one to the left of c1 -> c2 if upper)."""
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    d = np.linalg.norm(c2 - c1)
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(r1 * r1 - a * a)
    u = (c2 - c1) / d
    n = np.array([-u[1], u[0]])
    return c1 + a * u + (h if upper else -h) * n


def _angle(v) -> float:
    return math.atan2(v[1], v[0])


def assembled(name: str):
    """An assembled configuration built from the geometry directly (not from the
    compiler's equations): the angles of the system by name, and the other variables."""
    if name == "three_r_joints":
        t1, t2, t3 = 0.3, 0.3 + 0.5, 0.3 + 0.5 - 0.7
        tip = 4 * np.array([math.cos(t1), math.sin(t1)]) + 2 * np.array(
            [math.cos(t2), math.sin(t2)]) + np.array([math.cos(t3), math.sin(t3)])
        return {"j1": t1, "link2": t2, "link3": t3}, {"P_x": tip[0], "P_y": tip[1]}
    if name == "four_bar":
        t1 = 1.0
        tip = np.array([math.cos(t1), math.sin(t1)])
        rocker_end = _circles(tip, 3.0, (3.0, 0.0), 2.5, upper=True)
        return ({"j1": t1, "coupler": _angle(rocker_end - tip),
                 "j4": _angle(rocker_end - np.array([3.0, 0.0]))}, {})
    if name == "five_bar_joints":
        t1, t2 = 1.9, 1.2
        A = 1.5 * np.array([math.cos(t1), math.sin(t1)])
        B = np.array([2.0, 0.0]) + 1.5 * np.array([math.cos(t2), math.sin(t2)])
        P = _circles(A, 2.0, B, 2.0, upper=False)
        return ({"j1": t1, "j2": t2, "left_distal": _angle(P - A),
                 "right_distal": _angle(P - B)}, {"P_x": P[0], "P_y": P[1]})
    if name == "slider_crank_joints":
        t = 1.0
        crank = np.array([math.cos(t), math.sin(t)])
        s = crank[0] + math.sqrt(9 - crank[1] ** 2)
        return {"th": t, "conrod": _angle(np.array([s, 0.0]) - crank)}, {"s": s}
    if name == "planar_stewart_legs":
        phi = 0.3
        c, sn = math.cos(phi), math.sin(phi)
        x, y = c, 1.5 + sn  # B1 = B2 = (x - c, y - s) = (0, 1.5)
        B13 = [np.array([x - c, y - sn]), np.array([x - c, y - sn]), np.array([x + c, y + sn])]
        A = [np.array([-1.0, 0.0]), np.array([1.0, 0.0]), np.array([2.0, 0.0])]
        legs = {f"l{k + 1}": float(np.linalg.norm(A[k] - B13[k])) for k in range(3)}
        return {"platform": phi}, {"P_x": x, "P_y": y, **legs}
    if name == "three_rrr":
        P, phi = np.array([0.1, 0.2]), 0.0
        angles, values = {"platform": phi}, {"P_x": P[0], "P_y": P[1]}
        for k, a in enumerate((math.pi / 2, 7 * math.pi / 6, 11 * math.pi / 6), start=1):
            R = 2.0 * np.array([math.cos(a), math.sin(a)])
            B = P + 0.5 * np.array([math.cos(a + phi), math.sin(a + phi)])
            E = _circles(R, 1.2, B, 1.2, upper=True)
            angles[f"r{k}"], angles[f"b{k}"] = _angle(E - R), _angle(B - E)
        return angles, values
    raise KeyError(name)


def configuration(system, module, angles: dict, values: dict, seed: int = 0) -> np.ndarray:
    vals = dict(values)
    for a in system.angles:
        vals[a.cos], vals[a.sin] = math.cos(angles[a.name]), math.sin(angles[a.name])
    for lim in system.limits:  # the slack variables, from the limits' definitions
        if lim.kind == "distance":
            m, h = float((lim.lo + lim.hi) / 2), float((lim.hi - lim.lo) / 2)
            vals[lim.sin_name] = (vals[lim.variable] - m) / h
            vals[lim.cos_name] = math.sqrt(1 - vals[lim.sin_name] ** 2)
        else:
            theta = sum(n * angles[a] for a, n in lim.angle_terms) + float(lim.shift)
            mu, alpha = float((lim.lo + lim.hi) / 2), float((lim.hi - lim.lo) / 2)
            vals[lim.cos_name] = math.cos(theta - mu)
            vals[lim.sin_name] = math.sqrt(vals[lim.cos_name] - math.cos(alpha))
    rng = np.random.default_rng(seed)
    q = []
    for v in module.VARIABLES:
        if v.startswith("xi"):
            q.append(rng.uniform(0.1, 0.9))
        else:
            q.append(vals[v])
    return np.array(q)


@pytest.mark.parametrize("name", PLANAR_EXAMPLES)
def test_python_module_vanishes_at_an_assembled_configuration(name, tmp_path):
    from test_target_python import load, render_python
    system = compile_example(name)
    module = load(render_python(system, f"{name}.mbs"), tmp_path / f"m_{name}.py", f"m_{name}")
    q = configuration(system, module, *assembled(name))
    # inside the derived ranges
    assert np.all(q >= module.LOWER - 1e-12) and np.all(q <= module.UPPER + 1e-12), \
        [(v, x) for v, x, lo, hi in zip(module.VARIABLES, q, module.LOWER, module.UPPER)
         if not lo - 1e-12 <= x <= hi + 1e-12]
    n_phi = system.rank.n_phi
    np.testing.assert_allclose(module.residual(q)[:n_phi], 0.0, atol=1e-12)
    # a generic configuration moves off Phi = 0 when perturbed (the residual is not idle)
    assert np.abs(module.residual(q + 1e-3)[:n_phi]).max() > 1e-5
    # the Jacobian there against central differences
    h = 1e-6
    steps = h * np.eye(len(q))
    fd = (module.residual(q + steps) - module.residual(q - steps)).T / (2 * h)
    j = module.jacobian(q)
    np.testing.assert_allclose(j, fd, rtol=1e-6, atol=1e-6 * (1 + np.abs(j).max()))
    # and dPhi_q has full row rank there (independent equations, spec section 2)
    rows = j[:n_phi][:, [k for k, v in enumerate(module.VARIABLES) if not v.startswith("xi")]]
    assert np.linalg.matrix_rank(rows, tol=1e-9) == n_phi


# ---------------------------------------------------------------- check
PINNED_TWICE = """\
mechanism pinned_twice
planar
body bar
revolute j1: ground(0, 0) -- bar(0, 0)
revolute j2: ground(1, 0) -- bar(1, 0)
point P = bar(2, 0)
output P
singular wrt none
"""


def test_check_names_the_joints_of_dependent_equations(mbslc, tmp_path):
    """A bar pinned to the ground twice: j2's closure and j1's circle are dependent at its
    one configuration, and the warning says so by joint and line."""
    path = tmp_path / "pinned_twice.mbs"
    path.write_text(PINNED_TWICE, encoding="utf-8")
    code, out, err = mbslc("check", str(path))
    assert code == 0, err
    assert ("rank dPhi_q: 4 < ne = 5 at every assembled configuration found (redundant "
            "equations)") in out
    assert ("warning: the mechanism is overconstrained: the Grübler–Kutzbach count gives "
            "mobility -1, but the assembled configurations found are rigid (mobility 0): the "
            "constraints of joints j1, j2 are dependent") in err
    assert "note: equation 1: closure of revolute j2 (line 5)" in err
    assert "note: equation 5: circle of angle j1" in err
