"""The provenance line of every table a benchmark writes into docs/results/: the command and the commit."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CODE = ("runtime", "derive", "generated", "benchmarks", "pyproject.toml")


def commit() -> str:
    """The checkout's short commit hash, with "+ changes" if the code that makes the numbers (the package,
    the derivation, the generated C, the benchmarks) differs from it in the work tree."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + (" + changes" if git("status", "--porcelain", "--untracked-files=no", "--", *CODE) else "")


def provenance(prefix: str = "") -> str:
    """'Written by `<this command>` at commit <hash>': the line under a written table's title."""
    command = " ".join(["python", *(shlex.quote(a) for a in sys.argv)])
    return f"Written by `{prefix}{command}` at commit {commit()}"
