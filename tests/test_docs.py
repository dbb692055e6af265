"""The user's reference (docs/*.md) stays true: every ```mbs block compiles, every
```mbs-error block fails with a located MbslError, and every relative link in README.md
and docs/*.md points to a file of the repository (none into ../shared)."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from conftest import ROOT
from mbsl.driver import compile_text
from mbsl.errors import MbslError
from mbsl.passes import Options

DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
REQUIRED = ["language.md", "mechanisms.md", "cli.md", "cuik.md"]

FENCE = re.compile(r"^```([^\s`]*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)


def blocks(kind: str):
    """(page, line, text) of every fenced block of that language in docs/*.md."""
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            if m.group(1) == kind:
                out.append((page.name, text.count("\n", 0, m.start()) + 1, m.group(2)))
    return out


def _id(block):
    return f"{block[0]}:{block[1]}"


def test_the_reference_pages_exist_and_have_examples():
    for name in REQUIRED:
        assert (DOCS / name).is_file(), name
    by_page = {page for page, _, _ in blocks("mbs")}
    assert {"language.md", "mechanisms.md", "cli.md"} <= by_page
    assert len(blocks("mbs")) >= 15 and len(blocks("mbs-error")) >= 5


def test_the_fences_are_found():
    """The extractor itself: a block of each kind, and an unmarked one left alone."""
    text = "a\n```mbs\nvar x in [0, 1]\n```\n```\nnot mbs\n```\n```mbs-error\nvar\n```\n"
    found = [(m.group(1), m.group(2)) for m in FENCE.finditer(text)]
    assert found == [("mbs", "var x in [0, 1]\n"), ("", "not mbs\n"), ("mbs-error", "var\n")]


@pytest.mark.parametrize("block", blocks("mbs"), ids=_id)
def test_example_compiles(block):
    page, line, text = block
    system = compile_text(text, f"{page}:{line}.mbs", frontend="mbs")
    assert system.equations, f"{page}:{line}: no equations"
    # an example of the reference says nothing wrong: no warning, and where it has rank
    # conditions they are not degenerate (a 5-DOF arm asked for the axis its last joint
    # turns about held everywhere)
    assert not system.warnings, [w.message for w in system.warnings]
    if system.rank is not None:
        from mbsl.report import degeneracy_report
        numeric, warnings = degeneracy_report(system)
        assert not warnings, (page, line, [w.message for w in warnings])


@pytest.mark.parametrize("block", blocks("mbs-error"), ids=_id)
def test_error_example_fails_with_a_located_error(block):
    page, line, text = block
    with pytest.raises(MbslError) as info:
        compile_text(text, f"{page}:{line}.mbs", frontend="mbs")
    assert info.value.diagnostic.span is not None, f"{page}:{line}: an error without a location"
    assert "Traceback" not in str(info.value)


@pytest.mark.parametrize("block", blocks("cuik"), ids=_id)
def test_cuik_example_is_read_and_gets_rank_conditions(block):
    page, line, text = block
    plain = compile_text(text, f"{page}:{line}.cuik", frontend="cuik")
    first = plain.variables[0].name
    ranked = compile_text(text, f"{page}:{line}.cuik", Options(wrt=(first,)), frontend="cuik")
    assert plain.equations and len(ranked.equations) > len(plain.equations)


def test_there_is_a_cuik_example():
    assert blocks("cuik")


# ------------------------------------------------------------------ links
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def links(path: Path):
    """(line, target) of every Markdown link and image outside code blocks and spans."""
    text = path.read_text(encoding="utf-8")
    prose = FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    prose = re.sub(r"`[^`\n]*`", "", prose)
    return [(prose.count("\n", 0, m.start()) + 1, m.group(1)) for m in LINK.finditer(prose)]


def test_the_link_finder():
    page = "see [a](docs/a.md), ![p](x.png \"t\") and `[b](not/a/link)`\n```\n[c](d)\n```\n"
    tmp = ROOT / "tests" / "__links_probe.md"
    try:
        tmp.write_text(page, encoding="utf-8")
        assert links(tmp) == [(1, "docs/a.md"), (1, "x.png")]
    finally:
        tmp.unlink()


@pytest.mark.parametrize("page", [ROOT / "README.md"] + PAGES, ids=lambda p: p.name)
def test_relative_links_point_into_the_repository(page):
    bad = []
    for line, target in links(page):
        url = urlparse(target)
        if url.scheme or target.startswith("#"):
            continue
        path = (page.parent / unquote(url.path)).resolve()
        inside = path == ROOT or ROOT in path.parents
        if not inside or not path.exists():
            bad.append(f"{page.name}:{line}: {target}")
    assert not bad, bad


def test_readme_sends_no_one_to_the_shared_folder():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "shared/spec" not in text
    assert not [t for _, t in links(ROOT / "README.md") if "shared" in t]
    for name in ("docs/language.md", "docs/mechanisms.md", "docs/cli.md", "docs/cuik.md"):
        assert f"]({name}" in text, name
