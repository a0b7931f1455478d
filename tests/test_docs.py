"""Every code block of the README and the documentation runs, as a new user would run it.

Each ```python block of a file runs in order in one namespace (in a fresh working directory); a block may be
skipped only with a first line ``# docs: skip (needs navservo[EXTRA])`` naming an extra that ``dev`` does not
include.  Every ``navservo COMMAND`` a shell block or an inline code span names must exist and every flag it
uses must be one of that command's.  The API reference lists every name of ``navservo.__all__``.
"""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import pytest

import navservo as nv
from navservo import cli

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
#: What sphinx-build and sphinx-gallery write into docs/ (not sources).
GENERATED = ("_build", "auto_examples", "api/generated", "sg_execution_times.rst")
#: Pages whose blocks take more than a few seconds (MuJoCo renders frames; a Dask cluster starts).
SLOW = {"docs/robot.md", "docs/cluster.md"}

FENCE = re.compile(r"^(?P<indent> *)```(?P<info>[^\n`]*)\n(?P<body>.*?)^(?P=indent)```[ \t]*$", re.M | re.S)
SKIP = re.compile(r"#\s*docs:\s*skip \(needs navservo\[(?P<extra>[a-z]+)\]\)")
SHELL = {"sh", "bash", "shell", "console"}


def sources() -> list[Path]:
    pages = [p for p in sorted(DOCS.rglob("*")) if p.suffix in (".md", ".rst")
             and not any(p.relative_to(DOCS).as_posix().startswith(g) for g in GENERATED)]
    return [ROOT / "README.md", *pages]


def blocks(text: str, languages) -> list[tuple[int, str]]:
    """(line, code) of every fenced block whose info string names one of ``languages``."""
    found = []
    for m in FENCE.finditer(text):
        if m.group("info").strip().split(" ")[0] in languages:
            body = "\n".join(line[len(m.group("indent")):] for line in m.group("body").splitlines())
            found.append((text.count("\n", 0, m.start()) + 2, body))
    return found


def dev_extras() -> set[str]:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    return {"dev", *re.findall(r"[a-z]+", extras["dev"][0].split("[", 1)[1])}


def run_python_blocks(path: Path, text: str) -> int:
    """Run the file's python blocks in order in one namespace; the number run."""
    namespace: dict = {"__name__": "__main__"}
    ran = 0
    for line, code in blocks(text, {"python", "py"}):
        skip = SKIP.search(code.splitlines()[0]) if code.strip() else None
        if skip:
            assert skip.group("extra") not in dev_extras(), (
                f"{path.name}:{line}: skipped for navservo[{skip.group('extra')}], which dev installs: run it")
            continue
        where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        exec(compile(code, f"{where}:{line}", "exec"), namespace)
        ran += 1
    return ran


def _cases():
    for path in sources():
        name = path.relative_to(ROOT).as_posix()
        yield pytest.param(path, id=name, marks=[pytest.mark.slow] if name in SLOW else [])


@pytest.mark.parametrize("path", list(_cases()))
def test_every_python_block_runs(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                 # blocks that write files write them here
    monkeypatch.setenv("MPLBACKEND", "Agg")
    run_python_blocks(path, path.read_text())


def test_a_failing_block_fails_the_test(tmp_path):
    text = "```python\nx = 1\n```\n\ntext\n\n```python\nprint(pixels)\n```\n"
    with pytest.raises(NameError, match="pixels"):
        run_python_blocks(tmp_path / "page.md", text)


def test_blocks_of_a_file_share_one_namespace_and_skips_name_an_extra_dev_lacks(tmp_path):
    page = tmp_path / "page.md"
    assert run_python_blocks(page, "```python\nx = 2\n```\n```python\nassert x == 2\n```\n") == 2
    assert run_python_blocks(page, "```python\n# docs: skip (needs navservo[gpu])\nraise SystemExit\n```\n") == 0
    with pytest.raises(AssertionError, match="which dev installs"):
        run_python_blocks(page, "```python\n# docs: skip (needs navservo[robot])\nraise SystemExit\n```\n")


def _helps() -> dict[str, str]:
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    return {name: parser.format_help() for name, parser in sub.choices.items()}


def navservo_commands(text: str) -> list[list[str]]:
    """Every ``navservo ...`` command line of the shell blocks and the inline code spans, as words."""
    lines = [line for _, code in blocks(text, SHELL) for line in code.replace("\\\n", " ").splitlines()]
    lines += re.findall(r"(?<!`)`(navservo [^`]+)`(?!`)", FENCE.sub("", text))
    commands = []
    for line in lines:
        line = line.split(" #", 1)[0]
        for part in re.split(r"&&|\|\||;|\|", line):
            words = shlex.split(part.replace("[", " ").replace("]", " "), posix=True)
            while words and "=" in words[0]:                 # VAR=value navservo ...
                words.pop(0)
            if words and words[0] == "navservo":
                commands.append(words)
    return commands


def check_commands(text: str, helps: dict[str, str]) -> list[str]:
    """What is wrong with the navservo commands the text names: unknown commands, unknown flags."""
    wrong = []
    for words in navservo_commands(text):
        if len(words) < 2 or words[1] in ("-h", "--help", "COMMAND"):
            continue
        if words[1] not in helps:
            wrong.append(f"navservo {words[1]}: no such command")
            continue
        for flag in (w.split("=", 1)[0] for w in words[2:] if w.startswith("--")):
            if not re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", helps[words[1]]):
                wrong.append(f"navservo {words[1]} {flag}: not a flag of the command")
    return wrong


def test_every_navservo_command_and_flag_the_docs_name_exists():
    helps = _helps()
    assert sum(len(navservo_commands(p.read_text())) for p in sources()) > 20
    wrong = {p.name: check_commands(p.read_text(), helps) for p in sources()}
    assert not {k: v for k, v in wrong.items() if v}


def test_the_command_check_finds_a_wrong_command_and_a_wrong_flag():
    text = "```sh\nnavservo compare --n 50 --fast\nnavservo train\n```\nand `navservo demo --out DIR`\n"
    assert check_commands(text, _helps()) == ["navservo compare --fast: not a flag of the command",
                                              "navservo train: no such command"]


def test_every_extra_the_docs_name_exists():
    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])
    named = {e for p in sources() for group in re.findall(r"(?:navservo|\.)\[([a-z,]+)\]", p.read_text())
             for e in group.split(",")}
    assert named and named <= extras, named - extras


def test_the_api_reference_lists_every_public_name():
    listed = set(re.findall(r"^   (\w+)$", (DOCS / "api.rst").read_text(), re.M))
    assert listed == set(nv.__all__)


def test_the_gallery_has_at_least_three_examples_and_the_readme_is_short():
    assert len(list((ROOT / "examples" / "gallery").glob("plot_*.py"))) >= 3
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250

