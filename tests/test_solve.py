"""mbslc solve: finding the cuik binary, the runner (progress, interrupt, clean-up), and
one end-to-end run with the real solver where it is installed.

The runner is tested with tests/fake_cuik.py, a STAND-IN executable: a small
Python script that replays a fixture .sol written by the real solver, box by
box, the way ``cuik NAME`` writes its NAME.sol. It solves nothing; it lets
the tests drive the progress display, Ctrl-C and the clean-up without a
CuikSuite install. The real binary is used only by
test_real_cuik_end_to_end, found like mbslc finds it (--cuik, $MBSL_CUIK,
PATH) and skipped when absent.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT, SOLUTIONS
from mbsl import solve
from mbsl.frontend.sol import read_file

FAKE = Path(__file__).resolve().parent / "fake_cuik.py"


@pytest.fixture
def stand_in(tmp_path):
    """An executable wrapper that runs the stand-in with this interpreter."""
    exe = tmp_path / "bin" / "cuik-stand-in"
    exe.parent.mkdir()
    exe.write_text(f"#!/bin/sh\nexec '{sys.executable}' '{FAKE}' \"$@\"\n")
    exe.chmod(0o755)
    return exe


def _replay(monkeypatch, name, **env):
    monkeypatch.setenv("FAKE_CUIK_REPLAY", str(SOLUTIONS / f"{name}.sol"))
    for k, v in env.items():
        monkeypatch.setenv(k, str(v))


# --------------------------------------------------------------- not found
def test_find_cuik_order(tmp_path):
    a, b = tmp_path / "a" / "cuik", tmp_path / "b" / "cuik"
    for exe in (a, b):
        exe.parent.mkdir()
        exe.write_text("#!/bin/sh\n")
        exe.chmod(0o755)
    path = str(b.parent)
    assert solve.find_cuik(None, {"PATH": path}) == str(b)
    assert solve.find_cuik(None, {"PATH": path, "MBSL_CUIK": str(a)}) == str(a)
    assert solve.find_cuik(str(b), {"PATH": "", "MBSL_CUIK": str(a)}) == str(b)
    with pytest.raises(solve.CuikNotFound, match="MBSL_CUIK=/nowhere/cuik: not an executable"):
        solve.find_cuik(None, {"PATH": path, "MBSL_CUIK": "/nowhere/cuik"})


def test_cuik_not_found_is_a_usage_error_that_says_what_to_do(mbslc, monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder
    monkeypatch.delenv("MBSL_CUIK", raising=False)
    picture = tmp_path / "p.png"
    code, out, err = mbslc("solve", str(EXAMPLES / "three_r.mbs"), "-o", str(picture))
    assert code == 2 and out == ""
    assert "the CUIK solver 'cuik' is not on PATH and MBSL_CUIK is not set" in err
    for hint in ("CuikSuite", "flex, bison, CLP, LAPACK and GSL", "MBSL_CUIK=/path/to/cuik",
                 "--cuik /path/to/cuik"):
        assert hint in err
    assert not picture.exists()
    code, _, err = mbslc("solve", str(EXAMPLES / "three_r.mbs"), "--cuik", str(tmp_path))
    assert code == 2 and "not an executable file" in err


# ------------------------------------------------------------------ runner
def test_runner_reports_progress_as_boxes_appear(stand_in, monkeypatch, tmp_path):
    _replay(monkeypatch, "slider_crank", FAKE_CUIK_DELAY=0.15)
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "s.cuik").write_text("")
    (folder / "s.param").write_text("SIGMA = 0.05\n")
    seen = []
    run = solve.run(str(stand_in), str(folder), "s", lambda t, k: seen.append((t, k)),
                    interval=0.05)
    assert run.returncode == 0 and not run.interrupted and run.boxes == 5
    times, counts = [t for t, _ in seen], [k for _, k in seen]
    assert times == sorted(times) and counts == sorted(counts) and counts[-1] == 5
    assert any(0 < k < 5 for k in counts)  # seen while the boxes were being written
    assert len(read_file(run.sol)[0].boxes) == 5


def test_solve_with_the_stand_in(mbslc, stand_in, monkeypatch, tmp_path):
    _replay(monkeypatch, "three_r", FAKE_CUIK_CHECK_SIGMA=0.2)
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    keep, csv, png = tmp_path / "kept", tmp_path / "b.csv", tmp_path / "b.png"
    code, out, err = mbslc("solve", str(EXAMPLES / "three_r.mbs"), "--sigma", "0.2", "--cuik",
                           str(stand_in), "--keep", str(keep), "--csv", str(csv), "-o", str(png))
    assert code == 0, err
    assert out.startswith("three_r: cuik finished in ") and "1179 solution boxes" in out
    assert sorted(p.name for p in keep.iterdir()) == ["three_r.cuik", "three_r.log",
                                                      "three_r.param", "three_r.sol"]
    # the .cuik it ran on is what the cuik target writes
    assert mbslc(str(EXAMPLES / "three_r.mbs"))[1] == (keep / "three_r.cuik").read_text()
    assert "SIGMA = 0.2" in (keep / "three_r.param").read_text()
    assert len(csv.read_text().splitlines()) == 1 + 1179
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert list((tmp_path / "tmp").iterdir()) == []  # the work folder is gone


def test_solve_faces_runs_each_face_system_and_draws_them_all(mbslc, stand_in, monkeypatch,
                                                              tmp_path):
    # the stand-in replays slider_crank.sol (5 boxes) for every face system it is given
    _replay(monkeypatch, "slider_crank")
    keep, csv, png = tmp_path / "kept", tmp_path / "b.csv", tmp_path / "b.png"
    code, out, err = mbslc("solve", str(EXAMPLES / "slider_crank_joints.mbs"), "--faces",
                           "--cuik", str(stand_in), "--keep", str(keep), "--csv", str(csv),
                           "-o", str(png))
    assert code == 0, err
    faces = ["interior", "at_stroke_lo", "at_stroke_hi"]
    for face in faces:  # each run's progress says which face it is
        assert f"cuik slider_crank_joints_{face}: " in err
    assert sorted(p.name for p in keep.iterdir()) == sorted(
        f"slider_crank_joints_{f}.{ext}" for f in faces for ext in ("cuik", "param", "sol",
                                                                     "log"))
    assert "at a bound: s = 4.5" in (keep / "slider_crank_joints_at_stroke_hi.cuik").read_text()
    assert "3 of 3 face systems (interior: 5 boxes; s = 2.5: 5 boxes; s = 4.5: 5 boxes); 15 " \
        "solution boxes" in out
    rows = csv.read_text().splitlines()
    assert len(rows) == 1 + 15 and [r.split(",")[0] for r in rows[1:]] == [
        str(k) for k in range(1, 16)]
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_a_failing_solver_is_an_error_with_its_output(mbslc, stand_in, monkeypatch,
                                                       tmp_path):
    _replay(monkeypatch, "slider_crank", FAKE_CUIK_EXIT=4)
    png = tmp_path / "p.png"
    code, out, err = mbslc("solve", str(EXAMPLES / "slider_crank.mbs"), "--cuik",
                           str(stand_in), "-o", str(png), "-q")
    assert code == 1 and "exited with status 4" in err
    assert "the stand-in was told to fail" in err and "the files are kept in" in err
    assert not png.exists()
    kept = err.split("the files are kept in ")[1].split(";")[0]
    assert (Path(kept) / "slider_crank.cuik").exists()


def test_ctrl_c_stops_the_solver_and_keeps_the_boxes(stand_in, tmp_path):
    # mbslc in a process of its own, so that SIGINT is a real Ctrl-C for it
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    pidfile = tmp_path / "solver.pid"
    env = dict(os.environ, TMPDIR=str(tmp), FAKE_CUIK_DELAY="0.01", FAKE_CUIK_PIDFILE=str(pidfile),
               FAKE_CUIK_REPLAY=str(SOLUTIONS / "three_r.sol"),
               PYTHONPATH=str(ROOT))
    keep, csv, png = tmp_path / "kept", tmp_path / "b.csv", tmp_path / "b.png"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mbsl.cli", "solve", str(EXAMPLES / "three_r.mbs"), "--sigma",
         "0.2", "--cuik", str(stand_in), "--keep", str(keep), "--csv", str(csv), "-o", str(png)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 60
        count = 0
        while count < 30 and time.monotonic() < deadline:  # wait for some boxes
            time.sleep(0.1)
            sols = list(tmp.glob("mbslc-solve-*/three_r.sol"))
            count = sols[0].read_bytes().count(b"}") if sols else 0
        assert count >= 30, "the stand-in wrote no boxes"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted after" in out
    solver = int(pidfile.read_text())
    with pytest.raises(ProcessLookupError):  # the solver is gone
        os.kill(solver, 0)
    sol, _ = read_file(str(keep / "three_r.sol"), partial=True)
    assert not sol.complete and 30 <= len(sol.boxes) < 1179
    assert f"{len(sol.boxes)} solution boxes" in out
    rows = csv.read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [b.number for b in sol.boxes]
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert list(tmp.iterdir()) == []  # copied to --keep, the work folder removed
    assert not list(tmp_path.glob(".mbslc-*")) and not list(keep.glob(".mbslc-*"))


# ------------------------------------------------------------- real solver
def _real_cuik():
    try:
        return solve.find_cuik(None)
    except solve.CuikNotFound:
        return None


@pytest.mark.skipif(_real_cuik() is None, reason="no cuik binary (PATH or MBSL_CUIK)")
def test_real_cuik_end_to_end(mbslc, tmp_path):
    keep = tmp_path / "kept"
    code, out, err = mbslc("solve", str(EXAMPLES / "slider_crank.mbs"), "--keep", str(keep),
                           "-o", str(tmp_path / "s.png"), "-q")
    assert code == 0, err
    sol, _ = read_file(str(keep / "slider_crank.sol"))
    assert sol.complete and sol.statistics.solution_boxes == len(sol.boxes) == 5
    # cuik names its input with the full path (here the temporary work folder)
    assert sol.sigma == 0.05 and sol.name == "slider_crank"
    assert os.path.basename(sol.system_file) == "slider_crank.cuik"
    # the isolated points traced numerically are in CUIK's boxes and vice versa
    code, out, err = mbslc("trace", str(EXAMPLES / "slider_crank.mbs"), "--compare",
                           str(keep / "slider_crank.sol"), "-q")
    assert code == 0, err
    assert "traced points on the CUIK boxes: 100.00 %" in out
    assert "CUIK boxes on the traced curves: 100.00 %" in out


@pytest.mark.skipif(_real_cuik() is None, reason="no cuik binary (PATH or MBSL_CUIK)")
def test_real_cuik_solves_the_faces(mbslc, tmp_path):
    code, out, err = mbslc("solve", str(EXAMPLES / "slider_crank_joints.mbs"), "--faces",
                           "--csv", str(tmp_path / "b.csv"), "-q")
    assert code == 0, err
    # the dead centre, the two points at the stroke's lower bound, nothing beyond reach
    assert "(interior: 1 box; s = 2.5: 2 boxes; s = 4.5: inconsistent); 3 solution " \
        "boxes" in out

