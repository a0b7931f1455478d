"""The habits of a maintained library: ruff and mypy pass on the sources (configured in pyproject.toml).

mypy checks the package as users import it: runtime/ is the package navservo and derive/ is
navservo.derive, so it runs on a tree of links with that layout (``mypy -p navservo``), where every
``from navservo import ...`` resolves (on runtime/ and derive/ as folders it would not)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _tool(name: str) -> str:
    exe = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    assert exe, f"{name} is not installed: pip install -e '.[dev]'"
    return exe


def package_tree(where: Path) -> Path:
    """where/navservo: links to runtime/'s modules and to derive/ as navservo/derive."""
    package = where / "navservo"
    package.mkdir()
    for path in ROOT.joinpath("runtime").iterdir():
        if path.suffix in (".py", ".pyi") or path.name in ("py.typed",):
            (package / path.name).symlink_to(path)
    (package / "derive").symlink_to(ROOT / "derive")
    return where


def test_ruff_passes():
    run = subprocess.run([_tool("ruff"), "check", "."], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_mypy_passes_on_the_package_as_installed(tmp_path):
    tree = package_tree(tmp_path)
    run = subprocess.run([_tool("mypy"), "--config-file", str(ROOT / "pyproject.toml"), "-p", "navservo"],
                         cwd=tree, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    modules = [*ROOT.glob("runtime/*.py"), *ROOT.glob("runtime/*.pyi"), *ROOT.glob("derive/*.py")]
    checked = re.search(r"no issues found in (\d+) source files", run.stdout)
    assert checked and int(checked.group(1)) >= len(modules) > 25, run.stdout
