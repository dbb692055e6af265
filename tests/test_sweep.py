"""mbslc sweep: families of sections on a Dask cluster (LocalCluster, 2 worker processes).

What is checked: a sweep's values (ranges exact, lists, a range inside a rotation, in
degrees, over the file's constants) and their located errors; a 9-section sweep of the
Gough-Stewart example equals the 9 single ``trace --section`` runs point for point; a
worker killed mid-sweep does not lose a section; a sweep stopped by Ctrl-C and run again
computes only the sections it lacks, and gives the same CSV; a failing section is
reported with its values while the others are computed; the cache key follows the
system and the options; .cuik and .urdf inputs; --solve runs the solver on each section.
"""

from __future__ import annotations

import csv
import glob
import io
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import EXAMPLES, SOLUTIONS, TESTS, cuiksuite

from mbsl import sweep
from mbsl.driver import compile_file
from mbsl.passes import Options

GS = str(EXAMPLES / "gough_stewart.mbs")
HEIGHTS = "platform.z = 0.8:1.6:9"
FAKE = TESTS / "fake_cuik.py"
POINTS = "80"  # seeds per section: enough for the curves, short enough for 9 of them


@pytest.fixture(scope="module")
def cluster():
    """A local cluster of 2 worker processes, as mbslc sweep starts one."""
    client, cluster, _ = sweep.connect(2, None)
    yield cluster
    client.close()
    cluster.close()


def _rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


# ------------------------------------------------------------------- values
def _axis(text: str, file: str = GS):
    system = compile_file(file, Options())
    return sweep.parse_axis(text, system, "--section 1")


def test_a_range_has_both_ends_and_exact_values():
    axis = _axis(HEIGHTS)
    assert axis.sections == tuple(f"platform.z = {v}" for v in
                                  ("0.8", "0.9", "1", "1.1", "1.2", "1.3", "1.4", "1.5", "1.6"))
    assert axis.values == (0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6)
    assert axis.column == "platform.z"


def test_a_list_keeps_its_values_as_written():
    axis = _axis("platform.z = 0.8, 2*0.6, 1.6")
    assert axis.sections == ("platform.z = 0.8", "platform.z = 2*0.6", "platform.z = 1.6")
    assert axis.values == (0.8, 1.2, 1.6)


def test_a_range_inside_a_rotation_in_degrees():
    axis = _axis("platform.orientation = rot(x, 0:40*deg:5)")
    assert axis.sections == tuple(f"platform.orientation = rot(x, {v})" for v in
                                  ("0", "10*deg", "20*deg", "30*deg", "40*deg"))
    assert axis.values == pytest.approx([k * 0.174532925199433 for k in range(5)], abs=1e-14)
    assert axis.labels[1] == "rot(x, 10*deg)"
    assert axis.column == "platform.orientation = rot(x, _)"


def test_a_range_over_the_files_constants():
    """l1 is a constant of the file: the sections keep its name, the values are numbers."""
    axis = _axis("P.x = l1/2:l1:3", str(EXAMPLES / "three_r_joints.mbs"))
    assert axis.sections == ("P.x = l1/2", "P.x = 3*l1/4", "P.x = l1")
    assert axis.values == (2.0, 3.0, 4.0)


def test_one_value_is_a_fixed_cut():
    assert _axis("platform.x = 0").sections == ("platform.x = 0",)


@pytest.mark.parametrize("text, message, column", [
    ("platform.z 0.8:1.6:9", "'=' is missing: a sweep section is QUANTITY = VALUES", 1),
    ("platform.z = 1, platform.x = 0", "one equation per sweep flag: give each swept "
                                       "quantity its own --section", 28),
    ("platform.z = 0.8:1.6:0", "the count of a range start:stop:count is a whole number of "
                               "values, at least 1, not '0'", 22),
    ("platform.z = 0.8:1.6:n", "not 'n'", 22),
    ("platform.z = 0.8:top:3", "undeclared name 'top'", 18),
    ("platform.z = 0.8,,1.6", "a value is missing here", 18),
    ("platform.z = 1/0:1:2", "division by zero", 16),
    ("platform.z = 0:1:2:3", "a range is start:stop:count, one per flag", 19),
    ("platform.z = 1 = 2", "one equation per sweep flag", 16),
])
def test_a_values_error_is_located_in_the_flag(mbslc, text, message, column):
    code, out, err = mbslc("sweep", GS, "--section", text, "--no-cache", "-q")
    assert code == 1, err
    assert err.startswith(f"--section 1:1:{column}: error: ") and message in err, err
    assert "Traceback" not in err and out == ""


def test_usage_errors(mbslc, tmp_path):
    code, _, err = mbslc("sweep", GS)
    assert code == 2 and "give at least one --section" in err
    code, _, err = mbslc("sweep", GS, "--section", HEIGHTS, "--workers", "0")
    assert code == 1 and "--workers must be at least 1, got 0" in err
    code, _, err = mbslc("sweep", GS, "--section", HEIGHTS, "--workers", "2",
                         "--scheduler", "tcp://127.0.0.1:1")
    assert code == 2 and "choose one" in err
    code, _, err = mbslc("sweep", GS, "--section", HEIGHTS, "-o", str(tmp_path / "p.gif"))
    assert code == 1 and "cannot tell the picture format" in err


# ------------------------------------------------------------ on a cluster
@pytest.fixture(scope="module")
def heights(cluster, tmp_path_factory):
    """The 9-section sweep of the Gough-Stewart example, run once (its cache, CSV, output)."""
    folder = tmp_path_factory.mktemp("heights")
    cache = folder / "cache"
    args = ["sweep", GS, "--section", HEIGHTS, "--points", POINTS, "--plot",
            "platform.x,platform.y", "--cache", str(cache), "--csv", str(folder / "s.csv"),
            "-o", str(folder / "s.png"), "-q", "--scheduler", cluster.scheduler_address]
    out = subprocess.run([sys.executable, "-m", "mbsl.cli"] + args, capture_output=True,
                         text=True, cwd=folder, timeout=600)
    return folder, out


def test_a_sweep_is_the_single_traces_point_for_point(heights, mbslc, tmp_path):
    folder, run = heights
    assert run.returncode == 0, run.stderr
    assert re.fullmatch(r"gough_stewart: 9 sections \(9\), \d+ points; 9 computed, 0 from the "
                        r"cache; \d+\.\d s; wrote \S+s\.csv, \S+s\.png \(3-D\)\n", run.stdout)
    rows = _rows((folder / "s.csv").read_text())
    header, rows = rows[0], rows[1:]
    assert header[:4] == ["section", "platform.z", "component", "curve"]
    values = ("0.8", "0.9", "1", "1.1", "1.2", "1.3", "1.4", "1.5", "1.6")
    traced = 0
    for k, v in enumerate(values, 1):
        single = tmp_path / f"{k}.csv"
        code, _, err = mbslc("trace", GS, "--section", f"platform.z = {v}", "--points", POINTS,
                             "-q", "--csv", str(single))
        assert code == 0, err
        expected = _rows(single.read_text())
        assert expected[0] == header[2:]
        mine = [r[2:] for r in rows if r[0] == str(k)]
        assert all(r[1] == repr(float(v)) for r in rows if r[0] == str(k))
        assert mine == expected[1:], f"section {k} differs from trace --section"
        traced += len(mine)
    assert traced == len(rows) > 9 * 20  # every row is one of theirs; none is empty


def test_the_picture_overlays_a_swept_coordinate_in_3d_and_grids_two(heights):
    folder, _ = heights
    assert (folder / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    axes = [_axis(HEIGHTS)]
    cells = sweep.grid(axes)
    cache = sweep.Cache(str(folder / "cache"))
    system = compile_file(GS, Options())
    jobs = [sweep.Job(Path(GS).read_text(), GS, (axes[0].sections[k],),
                      points=int(POINTS)) for (k,) in cells]
    keys = [sweep.job_key(sweep.system_digest(system), j) for j in jobs]
    results = [cache.load(k) for k in keys]
    assert all(r is not None for r in results)  # the CLI's keys are the API's
    xy = ("platform_x", "platform_y")
    assert sweep.picture(axes, cells, results, xy, {}, "gs", "png")[1] == "3d"
    assert sweep.picture(axes, cells, results, xy, {}, "gs", "png", "grid")[1] == "grid"
    # the swept height is drawn: with the height as a picture axis, no 3-D
    assert sweep.picture(axes, cells, results, ("platform_x", "platform_z"), {}, "gs",
                         "png")[1] == "grid"


def test_a_rerun_takes_every_section_from_the_cache(heights, cluster):
    folder, _ = heights
    args = ["sweep", GS, "--section", HEIGHTS, "--points", POINTS, "--plot",
            "platform.x,platform.y", "--cache", str(folder / "cache"), "--csv",
            str(folder / "again.csv"), "-o", str(folder / "again.png"), "-q"]
    out = subprocess.run([sys.executable, "-m", "mbsl.cli"] + args, capture_output=True,
                         text=True, cwd=folder, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "9 computed" not in out.stdout and "0 computed, 9 from the cache" in out.stdout
    assert "dashboard" not in out.stderr  # no cluster started: nothing to compute
    assert (folder / "again.csv").read_bytes() == (folder / "s.csv").read_bytes()
    assert (folder / "again.png").read_bytes() == (folder / "s.png").read_bytes()


def test_a_killed_worker_loses_no_section(heights, tmp_path):
    """One worker is killed (SIGKILL) as the first section arrives: Dask runs its sections
    again elsewhere, and every result is the one the undisturbed sweep found."""
    folder, _ = heights
    client, cluster, _ = sweep.connect(2, None)
    try:
        axes = [_axis(HEIGHTS)]
        cells = sweep.grid(axes)
        system = compile_file(GS, Options())
        jobs = [sweep.Job(Path(GS).read_text(), GS, (axes[0].sections[k],),
                          points=int(POINTS)) for (k,) in cells]
        keys = [sweep.job_key(sweep.system_digest(system), j) for j in jobs]
        reference = sweep.Cache(str(folder / "cache"))
        pids = client.run(os.getpid)
        killed = []
        results = {}

        def done(i, result, cached):
            assert not cached
            if not killed:
                victim = sorted(pids.values())[0]
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)
            results[i] = result

        sweep.run_jobs(client, jobs, keys, sweep.Cache(str(tmp_path / "cache")), done)
        assert killed and sorted(results) == list(range(9))
        for i, key in enumerate(keys):
            expected = reference.load(key)
            assert "error" not in results[i]
            assert results[i]["labels"] == expected["labels"]
            assert len(results[i]["pieces"]) == len(expected["pieces"])
            for a, b in zip(results[i]["pieces"], expected["pieces"]):
                assert (a == b).all()
        assert set(client.run(os.getpid).values()) != set(pids.values())  # one was replaced
    finally:
        client.close()
        cluster.close()


def test_ctrl_c_then_a_rerun_computes_only_the_missing_sections(heights, tmp_path):
    folder, _ = heights
    cache = tmp_path / "cache"
    args = [sys.executable, "-m", "mbsl.cli", "sweep", GS, "--section", HEIGHTS, "--points",
            POINTS, "--plot", "platform.x,platform.y", "--cache", str(cache), "--csv",
            str(tmp_path / "s.csv"), "-o", str(tmp_path / "s.png"), "-q", "--workers", "2"]
    # a session of its own: Ctrl-C at a terminal signals the whole process group
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path, start_new_session=True)
    deadline = time.monotonic() + 300
    while len(glob.glob(str(cache / "*.npz"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    kept = len(glob.glob(str(cache / "*.npz")))
    assert proc.returncode == 130, err
    assert 2 <= kept < 9
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert re.search(rf"interrupted: {kept} of 9 sections done \(kept in the cache {cache}\); "
                     rf"run the same command again to compute the other {9 - kept}; nothing "
                     r"written\n$", err), err
    assert not (tmp_path / "s.csv").exists() and out == ""
    again = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{9 - kept} computed, {kept} from the cache" in again.stdout
    assert (tmp_path / "s.csv").read_bytes() == (folder / "s.csv").read_bytes()


def test_a_failing_section_is_reported_and_the_others_computed(mbslc, cluster, tmp_path):
    """j1 is limited to [-60, 60] degrees: the section at 90 degrees is refused (located in
    its own text), the two others are traced."""
    code, out, err = mbslc("sweep", str(EXAMPLES / "three_r_joints.mbs"), "--section",
                           "j1 = 0:90*deg:3", "--points", "40", "--no-cache", "-q",
                           "--csv", str(tmp_path / "s.csv"), "-o", str(tmp_path / "s.png"),
                           "--scheduler", cluster.scheduler_address)
    assert code == 1
    assert "3 sections (3), " in out and "2 computed, 0 from the cache, 1 failed" in out
    assert "mbslc sweep: section 3 (j1 = 90*deg) failed:\n--section 1:1:1: error: " in err
    assert "limit" in err and "Traceback" not in err
    rows = _rows((tmp_path / "s.csv").read_text())
    assert {r[0] for r in rows[1:]} == {"1", "2"}
    assert rows[0][:2] == ["section", "j1"]


def test_the_same_sections_twice_on_one_cluster(cluster):
    """Sweeps run one after another on one cluster (a benchmark's repeats, two users of one
    scheduler) each get their results: the second once found its tasks cancelled with the
    first's, which had the same keys."""
    from distributed import Client
    path = EXAMPLES / "three_r_joints.mbs"
    system = compile_file(str(path), Options())
    axis = sweep.parse_axis("P.x = 2, 3, 4", system, "--section 1")
    jobs = [sweep.Job(path.read_text(), str(path), (s,), points=20) for s in axis.sections]
    keys = [sweep.job_key(sweep.system_digest(system), j) for j in jobs]
    with Client(cluster.scheduler_address) as client:
        for _ in range(3):
            results = {}
            sweep.run_jobs(client, jobs, keys, sweep.Cache(None),
                           lambda i, r, cached: results.__setitem__(i, r))
            assert sorted(results) == [0, 1, 2]
            assert not [r["error"] for r in results.values() if "error" in r]


def test_the_cache_key_follows_the_system_and_the_options(tmp_path, monkeypatch):
    system = compile_file(GS, Options())
    text = Path(GS).read_text()
    job = sweep.Job(text, GS, ("platform.z = 1.1",))
    key = sweep.job_key(sweep.system_digest(system), job)
    assert key == sweep.job_key(sweep.system_digest(compile_file(GS, Options())), job)
    changed = tmp_path / "gs.mbs"
    changed.write_text(text.replace("rp = 0.6", "rp = 0.61"))
    other = sweep.system_digest(compile_file(str(changed), Options()))
    assert sweep.job_key(other, job) != key  # another platform
    for field, value in (("points", 100), ("seed", 1), ("step", 0.04),
                         ("sections", ("platform.z = 1.2",)), ("mode", "solve")):
        import dataclasses
        assert sweep.job_key(sweep.system_digest(system),
                             dataclasses.replace(job, **{field: value})) != key, field
    # the file's name and text travel with the job but are not the key: the system is
    assert sweep.job_key(sweep.system_digest(system),
                         dataclasses.replace(job, file="elsewhere.mbs")) == key
    # another mbsl (its code changed, the version number perhaps not) has its own results
    monkeypatch.setattr(sweep, "code_digest", lambda: "another")
    assert sweep.job_key(sweep.system_digest(system), job) != key


def test_a_damaged_cache_entry_is_computed_again(tmp_path):
    cache = sweep.Cache(str(tmp_path))
    import numpy as np
    cache.store("k", {"names": ["a", "b"], "pieces": [np.ones((2, 2)), np.zeros((1, 2))],
                      "labels": [0, 1], "dimension": 1})
    back = cache.load("k")
    assert back["labels"] == [0, 1] and [p.shape for p in back["pieces"]] == [(2, 2), (1, 2)]
    (tmp_path / "k.npz").write_bytes(b"not an npz")
    assert cache.load("k") is None
    cache.store("e", {"error": "x"})  # failures are not kept: a rerun tries again
    assert not (tmp_path / "e.npz").exists()


def test_a_cuik_system_and_a_urdf_robot_sweep_alike(mbslc, cluster, tmp_path):
    # the report's singularity system of the 3R arm, as CUIK reads it
    code, out, err = mbslc("sweep", str(TESTS / "reference" / "seed_3R.cuik"),
                           "--section", "x = 3, 5", "--points", "30", "--no-cache", "-q",
                           "--csv", str(tmp_path / "c.csv"), "-o", str(tmp_path / "c.png"),
                           "--scheduler", cluster.scheduler_address)
    assert code == 0, err
    rows = _rows((tmp_path / "c.csv").read_text())
    x = rows[0].index("x")
    assert {r[0] for r in rows[1:]} == {"1", "2"}
    assert all(abs(float(r[x]) - float(r[1])) < 1e-9 for r in rows[1:])
    code, out, err = mbslc("sweep", str(TESTS / "urdf" / "double_pendulum.urdf"), "--section",
                           "joint1 = -0.5:0.5:3", "--points", "20", "--no-cache", "-q",
                           "--csv", str(tmp_path / "u.csv"), "-o", str(tmp_path / "u.png"),
                           "--scheduler", cluster.scheduler_address)
    assert code == 0, err
    assert "3 sections (3)" in out


def test_a_cuiksuite_world_file_sweeps_alike(mbslc, cluster, tmp_path):
    world = cuiksuite("cuik-world/WSSingularities__3R.world", "WSSingularities/3R.world")
    code, out, err = mbslc("sweep", str(world), "--wrt", "end_effector.x,end_effector.y",
                           "--section", "end_effector.x = 2, 4", "--points", "40", "--no-cache",
                           "-q", "--csv", str(tmp_path / "w.csv"), "-o", str(tmp_path / "w.png"),
                           "--scheduler", cluster.scheduler_address)
    assert code == 0, err
    rows = _rows((tmp_path / "w.csv").read_text())
    x = rows[0].index("end_effector_x")
    assert {r[0] for r in rows[1:]} == {"1", "2"}
    assert all(abs(float(r[x]) - float(r[1])) < 1e-9 for r in rows[1:])


def test_solve_runs_the_solver_on_each_section(mbslc, cluster, tmp_path):
    """--solve: tests/fake_cuik.py stands in for cuik, replaying the real five_bar.sol for
    each section; the points are the boxes' centres, under the system's own names."""
    exe = tmp_path / "cuik-stand-in"
    # the replayed file is named in the script: the workers were started before this test
    # and do not see an environment variable set here
    exe.write_text(f"#!/bin/sh\nFAKE_CUIK_REPLAY='{SOLUTIONS / 'five_bar.sol'}' "
                   f"exec '{sys.executable}' '{FAKE}' \"$@\"\n")
    exe.chmod(0o755)
    code, out, err = mbslc("sweep", str(EXAMPLES / "five_bar.mbs"), "--solve", "--cuik",
                           str(exe), "--section", "y = 1, 2", "--no-cache", "-q", "--csv",
                           str(tmp_path / "s.csv"), "-o", str(tmp_path / "s.png"),
                           "--scheduler", cluster.scheduler_address)
    assert code == 0, err
    from mbsl.frontend import sol
    boxes = sol.read_file(str(SOLUTIONS / "five_bar.sol"))[0]
    rows = _rows((tmp_path / "s.csv").read_text())
    assert len(rows) - 1 == 2 * len(boxes.boxes)
    first = boxes.boxes[0]
    k = boxes.names.index("x")
    row = rows[1]
    assert float(row[rows[0].index("x")]) == (first.lo[k] + first.hi[k]) / 2
