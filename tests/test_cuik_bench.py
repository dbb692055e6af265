"""benchmarks/bench_cuik.py: its twins are twins, and it runs or skips cleanly.

The benchmark compares the real CUIK solver on mbslc's system with a system
written by hand for the same singular set; these tests check that the hand
written systems under benchmarks/twins/ have the set of the mechanism they
stand for (the traced points of each, projected on P, within the trace's step
of the other's), and that without a cuik binary the script says so and exits
0. The solver runs themselves are the benchmark's (minutes), not the tests'.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import EXAMPLES, ROOT
from mbsl.driver import compile_file
from mbsl.numeric import NumericSystem
from mbsl.trace import trace

BENCH = ROOT / "benchmarks"
STEP = 0.05


def _traced_p(path, names=("P_x", "P_y", "P_z")):
    system = compile_file(str(path))
    num = NumericSystem.from_system(system)
    result = trace(num, 200, STEP, 0)
    return result.points[:, [num.index(n) for n in names]]


def _same_curves(ours, twin, at_least=200):
    """Every traced point of one within a step of the other's (max-norm)."""
    assert len(ours) > at_least and len(twin) > at_least
    to_ours, _ = cKDTree(ours).query(twin, p=np.inf)
    to_twin, _ = cKDTree(twin).query(ours, p=np.inf)
    assert to_ours.max() < STEP and to_twin.max() < STEP, (to_ours.max(), to_twin.max())


@pytest.fixture(scope="module")
def elbow():
    return _traced_p(EXAMPLES / "elbow_arm.mbs")


@pytest.mark.parametrize("twin", ["elbow_arm_eq", "elbow_arm_used_frames", "elbow_arm_plane"])
def test_elbow_twins_have_the_mechanisms_singular_set(elbow, twin):
    points = _traced_p(BENCH / "twins" / f"{twin}.mbs")
    assert len(points) > 500 and len(elbow) > 500
    to_mechanism, _ = cKDTree(elbow).query(points, p=np.inf)
    to_twin, _ = cKDTree(points).query(elbow, p=np.inf)
    # every traced point of one is within a step of the other's: the same curves
    assert to_mechanism.max() < STEP and to_twin.max() < STEP, (to_mechanism.max(),
                                                                to_twin.max())
    assert np.allclose(points[:, 2], 0.5)  # the section


@pytest.mark.parametrize("name, height", [("rotary_delta", -0.9), ("linear_delta", 1.0)])
def test_delta_twins_have_the_mechanisms_singular_set(name, height):
    """benchmarks/twins/NAME_eq.mbs (the rods' equations by hand; the rotary arm's cos^2 +
    sin^2 taken as 1) traces the example's set: each point within a step of the other's."""
    ours = _traced_p(EXAMPLES / f"{name}.mbs")
    twin = _traced_p(BENCH / "twins" / f"{name}_eq.mbs")
    assert len(ours) > 200 and len(twin) > 200
    to_ours, _ = cKDTree(ours).query(twin, p=np.inf)
    to_twin, _ = cKDTree(twin).query(ours, p=np.inf)
    assert to_ours.max() < STEP and to_twin.max() < STEP, (to_ours.max(), to_twin.max())
    assert np.allclose(twin[:, 2], height)


def test_three_rps_twin_has_the_mechanisms_singular_set():
    """benchmarks/twins/three_rps_eq.mbs (the platform's pose P, u, v; each leg's plane and
    length by hand; N_z from u x v) traces the example's set: every traced point of each,
    projected on P, within a step of the other's, and each twin point solves the
    example's Phi (its w = u x v) with dPhi_z singular there."""
    from mbsl.numeric import phi_indices
    ex = compile_file(str(EXAMPLES / "three_rps.mbs"))
    ex_num = NumericSystem.from_system(ex)
    ours = trace(ex_num, 200, STEP, 0).points
    twin_sys = compile_file(str(BENCH / "twins" / "three_rps_eq.mbs"))
    twin_num = NumericSystem.from_system(twin_sys)
    twin = trace(twin_num, 200, STEP, 0).points
    p_ours = ours[:, [ex_num.index(n) for n in ("P_x", "P_y", "P_z")]]
    p_twin = twin[:, [twin_num.index(n) for n in ("P_x", "P_y", "P_z")]]
    assert len(ours) > 200 and len(twin) > 200
    _same_curves(p_ours, p_twin, at_least=200)
    rows, q = phi_indices(ex)
    phi = NumericSystem.from_system(ex, equations=rows, variables=q)
    z = [k for k, n in enumerate(phi.names) if n not in ("p1", "p2", "p3")]
    for x in twin[::5]:
        v = dict(zip(twin_num.names, x))
        u = np.array([v["u_x"], v["u_y"], v["u_z"]])
        w = np.cross(u, [v["v_x"], v["v_y"], v["v_z"]])
        v.update({f"platform_{a}{c}": v[f"{a}_{c}"] for a in "uv" for c in "xyz"})
        v["platform_wz"] = w[2]
        f, jac = phi.FJ(np.array([v[n] for n in phi.names]))
        sv = np.linalg.svd(jac[:, z], compute_uv=False)
        assert np.abs(f).max() < 1e-9 and sv[-1] < 1e-8 * sv[0], (np.abs(f).max(), sv)
    assert np.allclose(p_twin[:, 2], 1.0)


def _bench(*args, env=None):
    return subprocess.run([sys.executable, str(BENCH / "bench_cuik.py"), *args], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=300)


def test_without_a_cuik_binary_the_benchmark_says_so_and_exits_0(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MBSL_CUIK"}
    env["PATH"] = str(tmp_path)  # an empty folder: no cuik on it
    proc = _bench(env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""
    assert "bench_cuik: skipped, no CUIK solver" in proc.stderr
    assert "MBSL_CUIK" in proc.stderr


def test_a_missing_named_binary_skips_too(tmp_path):
    proc = _bench("--cuik", str(tmp_path / "no-cuik"))
    assert proc.returncode == 0
    assert "skipped" in proc.stderr and "not an executable file" in proc.stderr


@pytest.mark.parametrize("args, message", [
    (("--only", "nothing"), "no case 'nothing'"),
    (("--file", "x.cuik"), "expected LABEL=SYSTEM.cuik:TRACED.mbs"),
    (("--file", "a-b=x.cuik:y.mbs"), "LABEL a name"),
    (("--repeat", "0"), "--repeat must be at least 1"),
    (("--limit", "0"), "--limit must be a positive number of seconds"),
    (("--limit", "nan"), "--limit must be a positive number of seconds"),
])
def test_usage_errors(args, message, tmp_path):
    fake = tmp_path / "cuik"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    proc = _bench("--cuik", str(fake), *args)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr


def test_a_run_over_its_limit_is_stopped_and_reported_unfinished(tmp_path):
    """A solver that does not finish (here one that sleeps) is stopped after --limit wall
    seconds, its row says so, and the benchmark goes on and exits 0."""
    import time
    fake = tmp_path / "cuik"
    fake.write_text("#!/bin/sh\nexec sleep 60\n")
    fake.chmod(0o755)
    start = time.monotonic()
    proc = _bench("--cuik", str(fake), "--limit", "1", "--repeat", "2",
                  "--file", f"slow={ROOT / 'tests' / 'twins' / 'four_bar_eq.mbs'}")
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - start < 40
    assert "slow run 1: unfinished, stopped after 1 s" in proc.stderr
    assert "slow run 2" not in proc.stderr  # the next run would be stopped too
    row = next(line for line in proc.stdout.splitlines() if line.startswith("| slow |"))
    assert "unfinished: stopped after 1 s wall" in row


def _load_bench():
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_cuik", BENCH / "bench_cuik.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("bench_cuik", module)  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _real_cuik():
    from mbsl.solve import CuikNotFound, find_cuik
    try:
        return find_cuik(None)
    except CuikNotFound:
        return None


@pytest.mark.skipif(_real_cuik() is None, reason="no cuik binary (PATH or MBSL_CUIK)")
def test_real_cuik_covers_the_3r_arm_by_its_joints(tmp_path):
    """The variable order's gain, through the benchmark's own code (about a minute of
    CUIK): with P_x, P_y declared first CUIK's boxes hold 98.1-98.4 % of the traced set
    at SIGMA 0.05 (6 runs); with the angles first, as before, 95.0-96.0 % (3 runs)."""
    bench = _load_bench()
    path = EXAMPLES / "three_r_joints.mbs"
    cuik, param, n_var = bench.compile_cuik(path, 0.05)
    assert cuik.index("P_x :") < cuik.index("P_y :") < cuik.index("c_j1 :")
    sol, _ = bench.solve_once(_real_cuik(), tmp_path, "three_r_joints", cuik, param, None)
    assert sol.complete and sol.sigma == 0.05 and len(sol.boxes) > 4000
    points_share, boxes_share, n_points = bench.measure(sol, bench.Traces().get(path))
    assert n_points > 4000
    assert points_share > 0.97 and boxes_share > 0.99, (points_share, boxes_share)


def test_gough_stewart_twin_has_the_mechanisms_singular_set():
    """benchmarks/twins/gough_stewart_eq.mbs (each leg's |P + R·b - A|^2 typed out, the
    frame's nine entries) traces the example's section: the platform's (x, y) at z = 1."""
    ours = _traced_p(EXAMPLES / "gough_stewart.mbs", ("platform_x", "platform_y", "platform_z"))
    twin = _traced_p(BENCH / "twins" / "gough_stewart_eq.mbs", ("x", "y", "z"))
    _same_curves(ours, twin, at_least=100)
    assert np.allclose(twin[:, 2], 1.0) and np.allclose(ours[:, 2], 1.0)


def test_puma_twin_has_the_mechanisms_singular_set():
    """benchmarks/twins/puma_arm_eq.mbs (the forearm's absolute angle g = j2 + j3, the
    wrist's frames by hand) traces the example's section, compared in (cos, sin) of the
    forearm's absolute angle and of j5. The twin's curves at j5 = pi are reached from
    400 seeds, not from the default 200 (the example's from 200)."""
    ours = _traced_p(EXAMPLES / "puma_arm.mbs", ("c_fore", "s_fore", "c_j5", "s_j5"))
    system = compile_file(str(BENCH / "twins" / "puma_arm_eq.mbs"))
    num = NumericSystem.from_system(system)
    twin = trace(num, 400, STEP, 0).points[:, [num.index(n) for n in ("cg", "sg", "c5", "s5")]]
    _same_curves(ours, twin, at_least=1000)
    # the textbook's families on the section: the wrist (sin j5 = 0) and the elbow
    # (sin j3 = 0, j3 = g - 0.5) are among the curves
    j5 = np.arctan2(twin[:, 3], twin[:, 2])
    j3 = np.arctan2(twin[:, 1], twin[:, 0]) - 0.5
    assert np.sum(np.abs(np.sin(j5)) < 1e-6) > 100 and np.sum(np.abs(np.sin(j3)) < 1e-6) > 100


@pytest.mark.skipif(_real_cuik() is None, reason="no cuik binary (PATH or MBSL_CUIK)")
def test_real_cuik_solves_the_slider_cranks_faces(tmp_path, capsys):
    """bench_cuik --faces on the slider-crank (well under a second of CUIK): the interior
    holds the dead centre, the stroke's lower bound the two limit points, and CUIK finds
    the upper bound's face inconsistent (beyond the crank and rod's reach); together they
    cover the whole system's traced set, without the whole system's two copies (xi and
    -xi) of each limit point."""
    bench = _load_bench()
    path = EXAMPLES / "slider_crank_joints.mbs"
    faces = bench.face_systems(path, 0.05)
    assert [f[0] for f in faces] == ["slider_crank_joints_interior",
                                     "slider_crank_joints_at_stroke_lo",
                                     "slider_crank_joints_at_stroke_hi"]
    (run,) = bench.run_faces("sc", _real_cuik(), tmp_path, faces, bench.Traces().get(path), 1,
                             None)
    assert (run.boxes, run.points_share, run.boxes_share, run.n_points) == (3, 1.0, 1.0, 3)
    assert "slider_crank_joints_at_stroke_hi: no solution (CUIK: inconsistent system)" in \
        capsys.readouterr().err
