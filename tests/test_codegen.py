"""generated/ is what the derivation produces now (the compare-or-update pattern)."""

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from navservo.derive import codegen

GENERATED = Path(__file__).resolve().parent.parent / "generated"


def test_checked_in_code_is_up_to_date():
    assert codegen.check(GENERATED) == []


def test_manifest_pins_generators_and_hashes_inputs():
    manifest = json.loads((GENERATED / codegen.MANIFEST).read_text())
    assert set(manifest["generators"]) == set(codegen.GENERATORS)
    assert manifest["inputs_sha256"] == codegen.inputs_hash()
    for name, digest in manifest["files"].items():
        assert hashlib.sha256((GENERATED / name).read_bytes()).hexdigest() == digest


def test_check_names_a_stale_file(tmp_path):
    stale = tmp_path / "generated"
    shutil.copytree(GENERATED, stale)
    target = stale / (codegen.BASENAME + ".c")
    target.write_text(target.read_text().replace("casadi_real", "double", 1))
    (stale / codegen.MODULE).unlink()
    problems = codegen.check(stale)
    assert any(codegen.BASENAME + ".c" in p and "differs" in p for p in problems)
    assert any(codegen.MODULE in p and "missing" in p for p in problems)


@pytest.mark.slow
def test_cli_check_exits_nonzero_when_stale(tmp_path):
    stale = tmp_path / "generated"
    shutil.copytree(GENERATED, stale)
    (stale / (codegen.BASENAME + ".h")).write_text("/* edited */\n")
    run = subprocess.run([sys.executable, "-m", "navservo.cli", "generate", "--check", "--dir", str(stale)],
                         capture_output=True, text=True)
    assert run.returncode == 1                      # (up to date, the in-process check above)
    assert codegen.BASENAME + ".h" in run.stdout
