"""Highlighting: the Pygments lexers and the TextMate grammar, against the compiler.

The word lists come from the compiler (mbsl.editor.vocabulary); these tests check that the
front end's keyword set is the grammar's, that the lexers give no error token on any
example or on the .cuik corpus, and that the committed TextMate grammar is the generated one
and scopes every keyword token of the compiler's own lexer as a keyword and every comment as
a comment (a small TextMate matcher over Python's re: per line, the leftmost match of the
patterns wins, the first pattern on a tie).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pygments = pytest.importorskip("pygments")
from pygments.lexers import get_lexer_by_name, get_lexer_for_filename  # noqa: E402
from pygments.token import Comment, Error, Keyword, Name  # noqa: E402

from conftest import CORPUS_NAMES, EXAMPLES, ROOT, corpus_file  # noqa: E402
from mbsl.editor import textmate  # noqa: E402
from mbsl.editor import vocabulary as V  # noqa: E402
from mbsl.frontend.mbs import KEYWORDS, STATEMENT_KEYWORDS, _parser  # noqa: E402
from mbsl.resources import grammar_path  # noqa: E402

MBS_FILES = sorted(EXAMPLES.glob("*.mbs")) + sorted((ROOT / "tests/fmt_corpus").glob("*.mbs"))


# ------------------------------------------------------------ one source of the words

def test_keywords_are_the_grammars_literals():
    rules = re.sub(r"//[^\n]*", "", grammar_path().read_text(encoding="utf-8"))
    literals = set(re.findall(r'"([A-Za-z]+)"', rules))
    assert KEYWORDS == literals


def test_statement_keywords_are_what_can_begin_a_statement():
    accepted = _parser().parse_interactive("").accepts() - {"$END", "SEMICOLON"}
    words = {_parser().get_terminal(t).pattern.value for t in accepted}
    assert set(STATEMENT_KEYWORDS) == words
    assert set(V.JOINT_KINDS) <= set(STATEMENT_KEYWORDS)


# --------------------------------------------------------------------------- Pygments

def test_lexers_are_registered_entry_points():
    assert get_lexer_by_name("mbsl").name == "MBSL"
    assert get_lexer_for_filename("robot.mbs").name == "MBSL"
    assert get_lexer_by_name("cuik").name == "CUIK"
    assert get_lexer_for_filename("robot.cuik").name == "CUIK"


def test_pygmentize_command():
    exe = Path(sys.executable).with_name("pygmentize")
    if not exe.exists():
        pytest.skip("no pygmentize beside this interpreter")
    result = subprocess.run([str(exe), "-l", "mbsl", "-f", "html", str(EXAMPLES / "four_bar.mbs")],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert '<span class="k">revolute</span>' in result.stdout


@pytest.mark.parametrize("path", MBS_FILES, ids=lambda p: p.name)
def test_mbsl_lexer_on_the_examples(path):
    text = path.read_text(encoding="utf-8")
    tokens = list(get_lexer_by_name("mbsl").get_tokens(text))
    assert not [v for t, v in tokens if t in Error]
    assert "".join(v for _, v in tokens).strip("\n") == text.strip("\n")
    # every keyword token of the compiler's lexer is a keyword here (after '.', an attribute)
    compiler = [(str(t), t.type) for t in _parser().lex(text)]
    mine = [(v, t) for t, v in tokens if v.strip() and t not in Comment]
    kinds = dict()
    for v, t in mine:
        kinds.setdefault(v, set()).add(t)
    for k, (word, _type) in enumerate(compiler):
        if word in KEYWORDS and not (k and compiler[k - 1][0] == "."):
            assert any(t in Keyword for t in kinds[word]), word


def test_mbsl_lexer_token_kinds():
    lexer = get_lexer_by_name("mbsl")
    toks = {v: t for t, v in lexer.get_tokens("revolute j: ground(0, 0) -- b(l, 0) # c\n"
                                            "section b.angle = sqrt(pi)*varx\n")
            if v.strip()}
    assert toks["revolute"] in Keyword and toks["section"] in Keyword
    assert toks["# c"] in Comment
    assert toks["angle"] in Name.Attribute
    assert toks["varx"] is Name and toks["sqrt"] in Name.Builtin
    assert toks["ground"] in Name.Builtin


def test_cuik_lexer_on_the_corpus():
    lexer = get_lexer_by_name("cuik")
    for path in [corpus_file(name) for name in CORPUS_NAMES]:
        text = path.read_text(encoding="utf-8")
        tokens = list(lexer.get_tokens(text))
        errors = [v for t, v in tokens if t in Error]
        assert not errors, (path.name, errors[:5])
        headers = [v for t, v in tokens if t in Keyword.Namespace]
        assert headers and all(v.startswith("[") for v in headers)


def test_cuik_lexer_on_generated_systems():
    from mbsl.driver import compile_file
    from mbsl.targets import TargetOptions, render
    lexer = get_lexer_by_name("cuik")
    text = render(compile_file(str(EXAMPLES / "three_rrr.mbs")), "cuik",
                  TargetOptions(source_name="three_rrr.mbs"))
    tokens = list(lexer.get_tokens(text))
    assert not [v for t, v in tokens if t in Error]
    assert ("[SYSTEM VARS]" in [v for t, v in tokens if t in Keyword.Namespace])


# ----------------------------------------------------------------------------- TextMate

def test_committed_textmate_grammar_is_the_generated_one():
    for path, data in textmate.outputs(ROOT).items():
        assert path.read_bytes() == data, f"{path}: run python -m mbsl.editor.textmate"
    package = json.loads((ROOT / "editors/vscode/package.json").read_text(encoding="utf-8"))
    (lang,) = package["contributes"]["languages"]
    (gram,) = package["contributes"]["grammars"]
    assert lang["extensions"] == [".mbs"] and gram["scopeName"] == textmate.SCOPE
    assert (ROOT / "editors/vscode" / gram["path"]).exists()
    config = json.loads((ROOT / "editors/vscode/language-configuration.json").read_text(
        encoding="utf-8"))
    assert config["comments"]["lineComment"] == "#"
    assert ["(", ")"] in config["brackets"] and ["[", "]"] in config["brackets"]


def tm_tokenize(grammar: dict, line: str) -> list[tuple[int, int, str]]:
    """(start, end, scope) of one line by the grammar's top-level match patterns."""
    pats = []
    for p in grammar["patterns"]:
        assert set(p) <= {"name", "match", "captures", "comment"}, "only match rules"
        pats.append((re.compile(p["match"]), p))
    out, pos = [], 0
    while pos < len(line):
        best = None
        for rx, p in pats:
            m = rx.search(line, pos)
            if m and m.end() > m.start() and (best is None or m.start() < best[0].start()):
                best = (m, p)
        if best is None:
            break
        m, p = best
        if "name" in p:
            out.append((m.start(), m.end(), p["name"]))
        for group, cap in p.get("captures", {}).items():
            if m.group(int(group)) is not None:
                out.append((m.start(int(group)), m.end(int(group)), cap["name"]))
        pos = m.end()
    return out


def scopes_at(spans, start, end):
    return {s for a, b, s in spans if a <= start and end <= b}


@pytest.mark.parametrize("path", MBS_FILES, ids=lambda p: p.name)
def test_textmate_grammar_scopes_keywords_and_comments(path):
    grammar = json.loads((ROOT / "editors/vscode/syntaxes/mbsl.tmLanguage.json").read_text(
        encoding="utf-8"))
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    spans = [tm_tokenize(grammar, line) for line in lines]
    tokens = list(_parser().lex(text, dont_ignore=True))
    significant = [t for t in tokens if not t.type.startswith("__IGNORE")]
    checked = {"keyword": 0, "comment": 0}
    for k, t in enumerate(significant):
        if t.type.startswith("__"):
            continue
        here = scopes_at(spans[t.line - 1], t.column - 1, t.end_column - 1)
        after_dot = k and str(significant[k - 1]) == "."
        if t.type == "COMMENT":
            assert any(s.startswith("comment.") for s in here), (t.line, str(t))
            checked["comment"] += 1
        elif str(t) in KEYWORDS and t.type != "NAME":
            want = "variable.other.property" if after_dot else "keyword."
            assert any(s.startswith(want) for s in here), (t.line, str(t), here)
            checked["keyword"] += 1
        elif t.type == "NAME":
            assert not any(s.startswith(("keyword.", "comment.")) for s in here), (t.line, t)
        elif t.type == "NUMBER":
            assert any(s.startswith("constant.numeric") for s in here), (t.line, t)
    assert checked["keyword"] > 0


def test_textmate_grammar_covers_every_keyword():
    grammar = json.loads((ROOT / "editors/vscode/syntaxes/mbsl.tmLanguage.json").read_text(
        encoding="utf-8"))
    for word in sorted(KEYWORDS):
        assert [s for a, b, s in tm_tokenize(grammar, word)
                if (a, b) == (0, len(word)) and s.startswith("keyword.")], word
    for line, scope in (("x1 # a comment", "comment."), ("y // another", "comment."),
                        ("P.angle", "variable.other.property"), ("varx", "variable.other"),
                        ("l1", "variable.other"), (".5e3", "constant.numeric")):
        assert any(s.startswith(scope) for _, _, s in tm_tokenize(grammar, line)), line


def test_vscode_extension_script_parses():
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is absent")
    result = subprocess.run([node, "--check", str(ROOT / "editors/vscode/extension.js")],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
