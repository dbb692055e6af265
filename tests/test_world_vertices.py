"""A joint's point given as a defining point of one of its link's bodies, 'N' or 'B:N'
(CuikSuite's readworld.y, point; polyhedron.c, GetPolyhedronDefiningPoint): the two points
of a cylinder or line, a sphere's centre, the points of segments. A mesh's, box's or prism's
vertex needs the polyhedron: a located error. Trisector.world's joints are written so; its
check against CuikSuite's own equations is in test_world.py."""

from __future__ import annotations

import pytest

from mbsl.errors import MbslError
from mbsl.frontend.world import import_text, parse_world

LINKS = """[LINKS]
ground
arm: sphere 0.1 (5,5,5)
     body "bodies/decor.off" decoration
     cylinder 0.1 (1,0,0) (3,0,0)
     line (0,2,0) (0,4,0)
     segments (1,1,1 ; 2,2,2 ; 3,3,3)
     body "bodies/arm.off"
[JOINTS]
"""


@pytest.mark.parametrize("point, expected", [
    ("0", [5, 5, 5]), ("0:0", [5, 5, 5]),      # the sphere's centre
    ("1:0", [1, 0, 0]), ("1:1", [3, 0, 0]),    # the cylinder's (the decoration mesh skipped)
    ("2:1", [0, 4, 0]), ("3:2", [3, 3, 3]),    # the line's second point, a segments' third
])
def test_defining_points(point, expected, tmp_path):
    text = LINKS + f"spherical: ground (0,0,0) arm {point}\n"
    w = parse_world(text, str(tmp_path / "w.world"))
    assert w.joints[0].points[2] == expected


def test_a_point_number_then_an_increment(tmp_path):
    text = LINKS + "revolute: ground (0,0,0) (0,0,1) arm 1:1+(0,0,1)\n"
    w = parse_world(text, str(tmp_path / "w.world"))
    assert w.joints[0].points[2:] == [[3, 0, 0], [3, 0, 1]]


@pytest.mark.parametrize("point, message", [
    ("4:0", "vertex number of the link's mesh: vertex 0 of the mesh (line 8)"),
    ("5:0", "link 'arm' has 5 bodies, no body 5"),
    ("1:2", "a cylinder has 2 defining points (from 0), no point 2"),
    ("1.5", "CuikSuite's point numbers are integers"),
])
def test_point_numbers_that_cannot_be_read(point, message, tmp_path):
    text = LINKS + f"spherical: ground (0,0,0) arm {point}\n"
    with pytest.raises(MbslError) as info:
        import_text(text, str(tmp_path / "w.world"))
    d = info.value.diagnostic
    assert message in d.message, d.message
    assert d.span is not None and d.span.line == 10 and d.span.column == 31
