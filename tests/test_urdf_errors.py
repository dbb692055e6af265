"""Errors of the URDF front end as whole rendered text: located in the .urdf, exit 1,
never a traceback; --base/--tip on other input a usage error (exit 2)."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

URDF = Path(__file__).resolve().parent / "urdf"


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def two_links(joint: str) -> str:
    return ('<robot name="r">\n  <link name="a"/>\n  <link name="b"/>\n'
            f'  {joint}\n</robot>\n')


CASES = {
    "malformed": (
        '<robot name="r">\n  <link name="a">\n  </lnk>\n</robot>\n', (),
        """\
bad.urdf:3:5: error: malformed XML: mismatched tag
    3 |   </lnk>
      |     ^
"""),
    "entity": (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [\n  <!ENTITY lol "lol">\n]>\n'
        '<robot name="r"><link name="a"/></robot>\n', (),
        """\
bad.urdf:3:3: error: a DOCTYPE that declares entities is refused (entity expansion is how 'billion laughs' and external-entity attacks work; URDF needs none): remove the declaration
    3 |   <!ENTITY lol "lol">
      |   ^~~~~~~~
"""),
    "billion_laughs": (
        '<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
        ' <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">\n]>\n'
        '<robot name="&lol2;"/>\n', (),
        """\
bad.urdf:3:2: error: a DOCTYPE that declares entities is refused (entity expansion is how 'billion laughs' and external-entity attacks work; URDF needs none): remove the declaration
    3 |  <!ENTITY lol "lol">
      |  ^~~~~~~~
"""),
    "external_entity": (
        '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
        '<robot name="&xxe;"/>\n', (),
        """\
bad.urdf:2:14: error: a DOCTYPE that declares entities is refused (entity expansion is how 'billion laughs' and external-entity attacks work; URDF needs none): remove the declaration
    2 | <!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
      |              ^~~~~~~~
"""),
    "missing_parent": (
        two_links('<joint name="j" type="revolute">\n    <parent link="bse"/>\n'
                  '    <child link="b"/>\n  </joint>'), (),
        """\
bad.urdf:5:5: error: joint 'j': its parent link 'bse' is not a link of the file
    5 |     <parent link="bse"/>
      |     ^~~~~~~
"""),
    "cycle": (
        '<robot name="r">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
        '  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>\n'
        '  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint>\n'
        '  <joint name="j3" type="continuous"><parent link="c"/><child link="a"/></joint>\n'
        '</robot>\n', (),
        """\
bad.urdf:7:3: error: the joints form a cycle through links 'a', 'c', 'b': URDF describes a tree
    7 |   <joint name="j3" type="continuous"><parent link="c"/><child link="a"/></joint>
      |   ^~~~~~
bad.urdf:6:3: note: joint 'j2'
    6 |   <joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint>
      |   ^~~~~~
bad.urdf:5:3: note: joint 'j1'
    5 |   <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>
      |   ^~~~~~
"""),
    "two_parents": (
        '<robot name="r">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
        '  <joint name="j1" type="continuous"><parent link="a"/><child link="c"/></joint>\n'
        '  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint>\n'
        '</robot>\n', (),
        """\
bad.urdf:6:3: error: link 'c' has two parents: 'a' (joint 'j1') and 'b' (joint 'j2'); URDF describes a tree (a closed loop is not URDF)
    6 |   <joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint>
      |   ^~~~~~
bad.urdf:5:3: note: joint 'j1' is here
    5 |   <joint name="j1" type="continuous"><parent link="a"/><child link="c"/></joint>
      |   ^~~~~~
"""),
    "two_roots": (
        '<robot name="r">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
        '  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>\n'
        '</robot>\n', (),
        """\
bad.urdf:4:3: error: the robot has 2 root links (links without a parent joint): 'a', 'c'; a URDF robot is one tree: join them with a joint
    4 |   <link name="c"/>
      |   ^~~~~
bad.urdf:2:3: note: root link 'a'
    2 |   <link name="a"/>
      |   ^~~~~
bad.urdf:4:3: note: root link 'c'
    4 |   <link name="c"/>
      |   ^~~~~
"""),
    "floating": (
        two_links('<joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>'),
        (), """\
bad.urdf:4:3: error: joint 'free' is floating (6 free coordinates): MBSL has no floating joint yet; to study the chain below it, give --base b
    4 |   <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>
      |   ^~~~~~
"""),
    "planar": (
        two_links('<joint name="slab" type="planar"><parent link="a"/><child link="b"/></joint>'),
        (), """\
bad.urdf:4:3: error: joint 'slab' is planar (motion in a plane, 3 freedoms): MBSL has no such joint yet; to study the chain below it, give --base b
    4 |   <joint name="slab" type="planar"><parent link="a"/><child link="b"/></joint>
      |   ^~~~~~
"""),
    "prismatic_without_limit": (
        two_links('<joint name="slide" type="prismatic">\n    <parent link="a"/><child link="b"/>'
                  '\n    <axis xyz="0 0 1"/>\n  </joint>'), (),
        """\
bad.urdf:4:3: error: prismatic joint 'slide' needs finite limits for the ranges of its distance and of the positions it moves (no <limit>): write <limit lower="..." upper="..."/> with lower < upper
    4 |   <joint name="slide" type="prismatic">
      |   ^~~~~~
"""),
    "revolute_mimic": (
        '<robot name="r">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
        '  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>\n'
        '  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>\n'
        '    <mimic joint="j1" multiplier="-1"/>\n  </joint>\n</robot>\n', (),
        """\
bad.urdf:7:5: error: joint 'j2' mimics joint 'j1' on the same chain: for revolute joints the relation of two angles would need both a cos and a sin equation next to both joints' circles (dependent rows, which make every configuration singular); not supported yet. Choose a tip that leaves one of them out, or remove the <mimic>
    7 |     <mimic joint="j1" multiplier="-1"/>
      |     ^~~~~~
bad.urdf:5:3: note: joint 'j1'
    5 |   <joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>
      |   ^~~~~~
"""),
    "unknown_type": (
        two_links('<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>'), (),
        """\
bad.urdf:4:3: error: joint 'j' has type 'hinge'; URDF's joint types are revolute, continuous, prismatic, fixed, floating, planar
    4 |   <joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>
      |   ^~~~~~
"""),
    "bad_number": (
        two_links('<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
                  '<origin xyz="0 0.1"/></joint>'), (),
        """\
bad.urdf:4:72: error: <origin xyz="0 0.1">: expected 3 numbers, got 2
    4 |   <joint name="j" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0 0.1"/></joint>
      |                                                                        ^~~~~~~
"""),
    "not_robot": ('<sdf version="1.6"/>\n', (), """\
bad.urdf:1:1: error: the root element is <sdf>; a URDF file's is <robot>
    1 | <sdf version="1.6"/>
      | ^~~~
"""),
    "xacro_element": (
        '<robot name="r" xmlns:xacro="http://ros.org/wiki/xacro">\n'
        '  <xacro:property name="l" value="1"/>\n</robot>\n', (), """\
bad.urdf:2:3: error: <xacro:property> is a xacro macro: expand the file with xacro first ('xacro robot.urdf.xacro > robot.urdf')
    2 |   <xacro:property name="l" value="1"/>
      |   ^~~~~~~~~~~~~~~
"""),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_error_text(case, in_tmp, mbslc):
    text, args, expected = CASES[case]
    (in_tmp / "bad.urdf").write_text(text, encoding="utf-8")
    code, out, err = mbslc("check", "bad.urdf", *args)
    assert (code, out) == (1, "")
    assert err == expected


def test_deep_nesting(in_tmp, mbslc):
    (in_tmp / "bad.urdf").write_text("<robot>" + "<a>" * 200 + "</a>" * 200 + "</robot>\n")
    code, _, err = mbslc("check", "bad.urdf")
    assert code == 1
    assert err.startswith("bad.urdf:1:305: error: elements nested more than 100 deep: "
                          "not a URDF file\n")


def test_huge_file_refused_by_size(in_tmp, mbslc):
    with open(in_tmp / "huge.urdf", "wb") as f:  # sparse: 100 MiB on disk costs nothing
        f.truncate(100 * 1024 * 1024)
    t0 = time.perf_counter()
    code, out, err = mbslc("check", "huge.urdf")
    assert time.perf_counter() - t0 < 2
    assert (code, out) == (1, "")
    assert err == ("huge.urdf: error: the file is 100.0 MiB (104857600 bytes); URDF files "
                   "over 16 MiB are refused (a robot's kinematics takes a few kB)\n")


def test_xacro_file(in_tmp, mbslc):
    (in_tmp / "arm.urdf.xacro").write_text("<robot/>\n")
    code, _, err = mbslc("check", "arm.urdf.xacro")
    assert code == 1
    assert err == ("arm.urdf.xacro: error: this is a xacro file (URDF macros): expand it "
                   "first, e.g. 'xacro robot.urdf.xacro > robot.urdf' (ROS's xacro), and give "
                   "mbslc the .urdf\n")


PANDA_ROBOT = """\
panda.urdf:6:1: error: {message}
    6 | <robot name="panda" xmlns:xacro="http://www.ros.org/wiki/xacro">
      | ^~~~~~
"""


@pytest.fixture
def panda(in_tmp):
    shutil.copy(URDF / "panda.urdf", in_tmp / "panda.urdf")
    return "panda.urdf"


def test_tied_tips(panda, mbslc):
    code, _, err = mbslc("check", panda)
    assert code == 1
    assert err == PANDA_ROBOT.format(message=(
        "2 chains from 'panda_link0' tie for the longest (8 moving joints), ending at "
        "'panda_leftfinger', 'panda_rightfinger': choose one with --tip LINK (a fixed frame "
        "such as a tool flange is allowed)")) + """\
panda.urdf:253:5: note: candidate tip 'panda_leftfinger'
  253 |     <link name="panda_leftfinger">
      |     ^~~~~
panda.urdf:293:5: note: candidate tip 'panda_rightfinger'
  293 |     <link name="panda_rightfinger">
      |     ^~~~~
"""


def test_tip_not_a_link(panda, mbslc):
    code, _, err = mbslc("import", panda, "--tip", "panda_hand_tc")
    assert code == 1
    assert err == PANDA_ROBOT.format(message="--tip panda_hand_tc: the file has no link "
                                     "'panda_hand_tc'; did you mean 'panda_hand_tcp'?")


def test_base_not_an_ancestor(panda, mbslc):
    code, _, err = mbslc("check", panda, "--base", "panda_rightfinger", "--tip",
                         "panda_leftfinger")
    assert code == 1
    assert err == """\
panda.urdf:253:5: error: the base 'panda_rightfinger' is not an ancestor of the tip 'panda_leftfinger' (they are on different branches); the base must be on the chain from the root to the tip
  253 |     <link name="panda_leftfinger">
      |     ^~~~~
panda.urdf:293:5: note: the base 'panda_rightfinger' is here
  293 |     <link name="panda_rightfinger">
      |     ^~~~~
"""


def test_base_below_the_tip(panda, mbslc):
    code, _, err = mbslc("check", panda, "--base", "panda_link5", "--tip", "panda_link3")
    assert code == 1
    assert "(it is below it: swap --base and --tip)" in err.splitlines()[0]


def test_base_drops_the_links_above(panda, mbslc):
    code, out, err = mbslc("import", panda, "--base", "panda_link2", "--tip", "panda_link4")
    assert code == 0, err
    assert "revolute panda_joint3: ground(0, -0.316, 0)" in out
    assert "panda.urdf:50:5: note: the base 'panda_link2' becomes the ground; left out above " \
           "it: links 'panda_link1', 'panda_link0'\n" in err


@pytest.mark.parametrize("command", ["check", "draw", "trace", "compile"])
def test_tip_on_mbs_is_a_usage_error(command, in_tmp, mbslc):
    (in_tmp / "m.mbs").write_text("var x in [0, 1]\neq x = 1\n")
    args = ([] if command == "compile" else [command]) + ["m.mbs", "--tip", "link"]
    code, out, err = mbslc(*args)
    assert code == 2
    assert err.endswith("error: --tip chooses the chain of a URDF robot (.urdf, or --from "
                        "urdf); 'm.mbs' is an MBSL file\n")


def test_import_refuses_its_input_as_output(panda, mbslc):
    before = (Path(panda)).read_bytes()
    code, _, err = mbslc("import", panda, "--tip", "panda_link7", "-o", "./panda.urdf")
    assert code == 1
    assert err == "panda.urdf: error: -o ./panda.urdf is the input file: choose another name\n"
    assert Path(panda).read_bytes() == before


def test_import_of_an_mbs_file(in_tmp, mbslc):
    (in_tmp / "m.mbs").write_text("var x in [0, 1]\n")
    code, _, err = mbslc("import", "m.mbs")
    assert code == 1
    assert err == ("m.mbs: error: mbslc import reads a robot's URDF file (.urdf) or a "
                   "CuikSuite .world file\n")


def test_from_urdf_on_another_extension(in_tmp, mbslc):
    shutil.copy(URDF / "double_pendulum.urdf", in_tmp / "pendulum.xml")
    code, out, err = mbslc("check", "pendulum.xml", "--from", "urdf")
    assert code == 0, err
    assert "mobility (numerical): 2" in out
    assert "Traceback" not in err
