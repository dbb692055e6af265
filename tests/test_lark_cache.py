"""The Lark tables cached in the user's cache folder (mbsl.resources.lark_parser)."""

import os
import stat

import pytest

from mbsl import resources

TEXT = "mechanism m\nvar x in [0, 1]\neq x^2 = 0.25\n"
OPTIONS = dict(parser="lalr", lexer="basic", propagate_positions=True,
               maybe_placeholders=True)


def test_cached_tables_parse_as_built_ones(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    built = resources.lark_parser(**OPTIONS)
    files = list((tmp_path / "mbslc" / "parsers").iterdir())
    assert len(files) == 1 and files[0].suffix == ".lark"
    loaded = resources.lark_parser(**OPTIONS)  # from the file
    assert loaded.parse(TEXT) == built.parse(TEXT)
    # other options, another file: two parsers do not overwrite each other's tables
    resources.lark_parser(start=["start", "section_items"], **OPTIONS)
    assert len(list((tmp_path / "mbslc" / "parsers").iterdir())) == 2


def test_a_damaged_cache_file_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    resources.lark_parser(**OPTIONS)
    (path,) = (tmp_path / "mbslc" / "parsers").iterdir()
    path.write_bytes(path.read_bytes()[:1000])  # a write cut short
    assert resources.lark_parser(**OPTIONS).parse(TEXT).data == "start"
    assert path.stat().st_size > 1000


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_cache_folder_still_parses(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    tmp_path.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        assert resources.cache_dir() is None
        assert resources.lark_parser(**OPTIONS).parse(TEXT).data == "start"
    finally:
        tmp_path.chmod(stat.S_IRWXU)


def test_no_cache_folder_still_parses(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))  # mkdir fails under a file
    assert resources.cache_dir() is None
    assert resources.lark_parser(**OPTIONS).parse(TEXT).data == "start"
