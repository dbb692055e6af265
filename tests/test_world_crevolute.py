"""CuikSuite's crevolute: a revolute joint coupled with the revolute joint before it
(readworld.y, crevolute_joint; joint.c, GenerateJointRangeEquations: the equation cos1 =
cos2 between the two joints' range variables, the cosines of their angles off their
ranges' centres). Imported as a revolute joint and 'eq cos(J2 - c2) = cos(J1 - c1)' in our
angles, whose limits' centres c1, c2 are CuikSuite's moved by the reference vectors' offset
and sign. Checked from the frames: CuikSuite's two angles, measured as it measures them,
keep cos(θ2 - centre2) = cos(θ1 - centre1) at every assembled configuration."""

from __future__ import annotations

import numpy as np
import pytest

from mbsl.errors import MbslError
from mbsl.numeric import assembled_configurations

from test_world import _cuik_angle, _frames, _own

# a planar chain about -z (our angles are minus CuikSuite's), the second joint's reference
# vectors 0.4 apart (an offset), and a spatial one (a third joint about another axis)
PLANAR = """
    [LINKS]
    base
    a: cylinder 0.1 (0,0,0) (1,0,0)
    b: cylinder 0.1 (0,0,0) (1,0,0)
    [JOINTS]
    revolute: base (0,0,0) (0,0,-1) a (0,0,0) (0,0,-1) range [-1,0.6] +(1,0,0) +(1,0,0)
    crevolute: a (1,0,0) (1,0,-1) b (0,0,0) (0,0,-1) range [0.2,1.4] +(1,0,0) +(cos(0.4),sin(0.4),0)
    """
SPATIAL = PLANAR.replace("    [JOINTS]\n", "    c: cylinder 0.1 (0,0,0) (1,0,0)\n    [JOINTS]\n") \
    + "    revolute: b (1,0,0) (2,0,0) c (0,0,0) (1,0,0)\n"


def _refs():
    n = np.array([0.0, 0.0, -1.0])
    return [(("base", "a"), n, np.array([1.0, 0, 0]), np.array([1.0, 0, 0]), (-1, 0.6)),
            (("a", "b"), n, np.array([1.0, 0, 0]),
             np.array([np.cos(0.4), np.sin(0.4), 0]), (0.2, 1.4))]


@pytest.mark.parametrize("text", [PLANAR, SPATIAL], ids=["planar", "spatial"])
def test_the_coupling_is_cuiksuites(text, tmp_path, mbslc):
    imported, system = _own(text, tmp_path)
    if text is SPATIAL:  # the bodies' frames as variables, to read them (test_world.ours)
        from mbsl.driver import compile_text
        from mbsl.passes import Options
        system = compile_text((tmp_path / "m.world").read_text(), str(tmp_path / "m.world"),
                              Options(outputs=("a.orientation", "b.orientation")))
    assert (imported.plane is not None) == (text is PLANAR)
    (eq,) = [l for l in imported.text.splitlines() if l.startswith("eq ")]
    assert "crevolute j2 coupled with j1" in eq
    num, configs = assembled_configurations(system, count=10)
    assert len(configs) == 10
    thetas = []
    for q in configs:
        frames = _frames(num.names, imported, q, system)
        t = []
        for (la, lb), n, r0, r1, (lo, hi) in _refs():
            theta = _cuik_angle(frames[la][0], n, r0, frames[lb][0], r1)
            assert lo - 1e-9 <= theta <= hi + 1e-9, (theta, lo, hi)
            t.append(theta - (lo + hi) / 2)
        assert abs(np.cos(t[0]) - np.cos(t[1])) < 1e-9, t
        thetas.append(t)
    # both branches of CuikSuite's coupling (equal and opposite offsets) are reached
    signs = {np.sign(a * b) for a, b in thetas if min(abs(a), abs(b)) > 1e-3}
    assert signs == {-1.0, 1.0}, thetas
    path = tmp_path / "m.world"
    code, out, err = mbslc("check", str(path))
    assert code == 0, err
    assert "(no redundant equation)" in out, out
    assert f"mobility (numerical): {1 if text is PLANAR else 2}" in out, out


@pytest.mark.parametrize("joints, message, line", [
    ("crevolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1) range [0,1] +(1,0,0) +(1,0,0)",
     "needs a revolute joint right before it", 6),
    ("spherical: base (0,0,0) a (0,0,0)\n"
     "crevolute: a (1,0,0) (1,0,1) b (0,0,0) (0,0,1) range [0,1] +(1,0,0) +(1,0,0)",
     "needs a revolute joint right before it", 7),
    ("revolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1)\n"
     "crevolute: a (1,0,0) (1,0,1) b (0,0,0) (0,0,1) range [0,1] +(1,0,0) +(1,0,0)",
     "the joint it is coupled with (line 6) has no range", 7),
    ("revolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1) range [0,1] +(1,0,0) +(1,0,0)\n"
     "crevolute: a (1,0,0) (1,0,1) b (0,0,0) (0,0,1)",
     "the crevolute joint (line 7) has no range", 7),
    ("revolute: base (0,0,0) (0,0,1) a (0,0,0) (0,0,1) range [0.5,0.5] +(1,0,0) +(1,0,0)\n"
     "crevolute: a (1,0,0) (1,0,1) b (0,0,0) (0,0,1) range [0,1] +(1,0,0) +(1,0,0)",
     "is one value, is not expressed", 6),
])
def test_couplings_that_cannot_be_expressed_are_located(joints, message, line, tmp_path):
    text = "[LINKS]\nbase\na\nb\n[JOINTS]\n" + joints + "\n"
    from mbsl.frontend.world import import_text
    with pytest.raises(MbslError) as info:
        import_text(text, str(tmp_path / "w.world"))
    d = info.value.diagnostic
    assert message in d.message, d.message
    assert d.span is not None and d.span.line == line, d.span
