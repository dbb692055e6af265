"""CuikSuite's [INCLUDE]: another .world file's constants, links and joints, every name of
it prefixed (readworld.l, Switch2File: 'PREFIX: "file.world"' makes its link 'base'
'PREFIX__base', which the including file names 'PREFIX::base'), the file found relative to
the top file's folder. Small files of our own, in tmp_path."""

from __future__ import annotations

import textwrap

import pytest

from mbsl.driver import compile_text
from mbsl.errors import MbslError
from mbsl.frontend.world import import_text, parse_world
from mbsl.passes import Options

ARM = """
[CONSTANTS]
  L := 1
[LINKS]
  base
  upper: cylinder 0.1 (0,0,0) (L,0,0)
[JOINTS]
  revolute: base (0,0,0) (0,0,1) upper (0,0,0) (0,0,1)
"""

TWO_ARMS = """
[CONSTANTS]
  L := 3
[INCLUDE]
  left: "arm.world"
  right: "arm.world"
[LINKS]
  bar
[JOINTS]
  fix: left::base right::base Tx(L)
  revolute: left::upper (left::L,0,0) (left::L,0,1) bar (0,0,0) (0,0,1)
  revolute: right::upper (1,0,0) (1,0,1) bar (L,0,0) (L,0,1)
"""


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def test_two_included_arms_close_a_loop(tmp_path, mbslc):
    """One file included twice under two prefixes: two arms, the first link of the first
    the ground, their constants apart (left::L is the arm's 1, L the top file's 3), held
    together by the top file's bar: a planar four-bar (mobility 1)."""
    _write(tmp_path, "arm.world", ARM)
    top = _write(tmp_path, "two.world", TWO_ARMS)
    w = parse_world(top.read_text(), str(top))
    assert [l.name for l in w.links] == ["left__base", "left__upper", "right__base",
                                         "right__upper", "bar"]
    assert w.constants == {"L": 3.0, "left__L": 1.0, "right__L": 1.0}
    imported = import_text(top.read_text(), str(top))
    text = imported.text
    assert "link 'left__base', the first of [LINKS], is the ground" in text
    # provenance: the included file and its line
    assert "revolute j1: ground(0, 0) -- left__upper(0, 0)  # arm.world line 7: revolute " \
        "left__base -- left__upper" in text, text
    assert "# arm.world line 5" in text and "# line 10: revolute left__upper -- bar" in text
    (span,) = {s for s in imported.line_spans.values() if s.line == 7 and
               s.file.endswith("arm.world")} or {None}
    assert span is not None
    assert set(imported.sources) == {str(tmp_path / "arm.world")}
    code, out, err = mbslc("check", str(top))
    assert code == 0, err
    assert "mobility (numerical): 1" in out and "(no redundant equation)" in out, out


def test_a_diagnostic_in_an_included_file_is_located_there(tmp_path, mbslc):
    _write(tmp_path, "arm.world", ARM.replace("upper (0,0,0) (0,0,1)", "uper (0,0,0) (0,0,1)"))
    top = _write(tmp_path, "two.world", TWO_ARMS)
    with pytest.raises(MbslError) as info:
        import_text(top.read_text(), str(top))
    d = info.value.diagnostic
    assert d.span.file == str(tmp_path / "arm.world") and d.span.line == 7
    assert "unknown link 'left__uper'" in d.message


def test_an_include_cycle_is_a_located_error(tmp_path):
    _write(tmp_path, "a.world", '[INCLUDE]\n  x: "b.world"\n[LINKS]\n  g\n')
    _write(tmp_path, "b.world", '[LINKS]\n  h\n[INCLUDE]\n  y: "a.world"\n')
    top = tmp_path / "a.world"
    with pytest.raises(MbslError) as info:
        import_text(top.read_text(), str(top))
    d = info.value.diagnostic
    assert d.message == "[INCLUDE] cycle: a.world includes b.world includes a.world"
    assert d.span.file == str(tmp_path / "b.world") and (d.span.line, d.span.column) == (4, 6)


def test_a_file_including_itself(tmp_path):
    top = _write(tmp_path, "self.world", '[INCLUDE]\n  me: "self.world"\n')
    with pytest.raises(MbslError) as info:
        import_text(top.read_text(), str(top))
    assert "cycle: self.world includes self.world" in info.value.diagnostic.message
    assert info.value.diagnostic.span.line == 2


def test_a_missing_included_file_is_a_located_error(tmp_path):
    top = _write(tmp_path, "top.world", '[INCLUDE]\n  robot: "robots/arm.world"\n')
    with pytest.raises(MbslError) as info:
        import_text(top.read_text(), str(top))
    d = info.value.diagnostic
    assert "cannot open the included file 'robots/arm.world'" in d.message
    assert (d.span.file, d.span.line, d.span.column) == (str(top), 2, 10)


def test_nested_includes_resolve_from_the_top_file_as_cuiksuite_does(tmp_path):
    """CuikSuite opens every included file relative to the top file's folder
    (GetFilePath(rw_filename)), an include inside an include too; the inner prefix is
    CuikSuite's, 'OUTER_OUTER__NAME'."""
    _write(tmp_path, "arm.world", ARM)
    _write(tmp_path, "robots/robot.world", '[INCLUDE]\n  inner: "arm.world"\n')
    top = _write(tmp_path, "top.world", '[INCLUDE]\n  r: "robots/robot.world"\n')
    w = parse_world(top.read_text(), str(top))
    assert [l.name for l in w.links] == ["r_r__inner__base", "r_r__inner__upper"]


def test_a_bad_include_item(tmp_path):
    top = _write(tmp_path, "top.world", '[INCLUDE]\n  robot "arm.world"\n')
    with pytest.raises(MbslError) as info:
        import_text(top.read_text(), str(top))
    assert "expected ':' after 'robot' in [INCLUDE]" in info.value.diagnostic.message
