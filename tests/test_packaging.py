"""The build as users meet it: libnavservo through CMake, pkg-config and find_package; one version;
an sdist that holds every file the build needs."""

import re
import shutil
import subprocess
import sys
import tarfile
import tomllib
from importlib import metadata

import pytest

import navservo as nv
from conftest import ROOT, cmake
from test_docs import SHELL, blocks

pytestmark = pytest.mark.slow


def _run(args, **kw):
    run = subprocess.run(list(map(str, args)), capture_output=True, text=True, timeout=300, **kw)
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    return run.stdout


def _converged(output: str) -> bool:
    """servo_example's last line: "after N frames (T s): q = (...), |q - q*| = E"."""
    error = float(output.strip().splitlines()[-1].rsplit("=", 1)[1])
    return error < 1e-6


@pytest.fixture(scope="module")
def installed(c_build, tmp_path_factory):
    prefix = tmp_path_factory.mktemp("prefix")
    cmake("--install", c_build, "--prefix", prefix)
    return prefix


def test_the_build_makes_both_libraries_and_the_examples(c_build):
    for name in ("libnavservo.a", "libnavservo.so", "servo_example"):
        assert (c_build / name).exists(), name
    assert _converged(_run([c_build / "servo_example"]))


def test_the_c_library_page_builds_installs_and_links_as_it_says(tmp_path):
    """docs/c_library.md's shell block, run as written in a copy of the sources a C user needs: CMake builds
    and installs libnavservo, and the issue's command (cc examples/servo_example.c $(pkg-config --cflags
    navservo) $(pkg-config --libs --static navservo)) builds a program that runs."""
    assert shutil.which("pkg-config"), "pkg-config is required"
    for part in ("CMakeLists.txt", "generated", "runtime/c", "examples"):
        source, target = ROOT / part, tmp_path / part
        if source.is_dir():
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("*.png", "gallery"))
        else:
            shutil.copy(source, target)
    (block,) = [code for _, code in blocks((ROOT / "docs/c_library.md").read_text(), SHELL)]
    assert "$(pkg-config --cflags navservo) $(pkg-config --libs --static navservo)" in block
    output = _run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path)
    assert output.splitlines()[-1].startswith("after "), output[-500:]      # the last program ran to its end
    installed = tmp_path / "install"
    assert sorted(p.name for p in (installed / "include/navservo").iterdir()) == [
        "nav.h", "navservo_batch.h", "navservo_enums.h", "navservo_generated.h", "servo.h"]
    env = {"PKG_CONFIG_PATH": str(installed / "lib/pkgconfig"), "PATH": "/usr/bin:/bin"}
    assert _run(["pkg-config", "--modversion", "navservo"], env=env).strip() == nv.__version__
    assert _converged(_run([tmp_path / "servo_example"]))


def test_the_installed_library_is_a_cmake_package(installed, tmp_path):
    (tmp_path / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.18)\nproject(user C)\nfind_package(navservo 0.1 REQUIRED)\n"
        f"add_executable(servo_example {ROOT / 'examples/servo_example.c'})\n"
        "target_link_libraries(servo_example PRIVATE navservo::static)\n")
    cmake("-S", tmp_path, "-B", tmp_path / "build", f"-DCMAKE_PREFIX_PATH={installed}")
    cmake("--build", tmp_path / "build")
    assert _converged(_run([tmp_path / "build/servo_example"]))


def test_a_cpp_program_links_the_installed_library(installed, tmp_path):
    """The headers declared no C linkage: a C++ program compiled but did not link (nav_servo_message(int)); and
    pkg-config's flags let it include <navservo/servo.h>."""
    gxx = shutil.which("g++") or shutil.which("c++")
    assert gxx, "a C++ compiler is required"
    (tmp_path / "user.cpp").write_text(
        '#include <navservo/servo.h>\n#include <cstdio>\n'
        'int main() {\n    nav_servo_params p{};\n    static nav_servo s;\n'
        '    std::printf("%d %s\\n", nav_servo_init(&s, &p), nav_servo_message(NAV_SERVO_E_CAMERA));\n}\n')
    env = {"PKG_CONFIG_PATH": str(installed / "lib/pkgconfig"), "PATH": "/usr/bin:/bin"}
    flags = _run(["pkg-config", "--cflags", "--libs", "navservo"], env=env).split()
    _run([gxx, "-std=c++17", tmp_path / "user.cpp", "-o", tmp_path / "user", *flags])
    code, message = _run([tmp_path / "user"]).split(" ", 1)
    assert int(code) == -10 and "camera" in message


def test_the_version_is_stated_once():
    header = (ROOT / "runtime/c/servo.h").read_text()
    parts = [re.search(rf"#define NAVSERVO_VERSION_{p} (\d+)", header).group(1) for p in ("MAJOR", "MINOR", "PATCH")]
    assert nv.__version__ == ".".join(parts) == metadata.version("navservo")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]


def test_the_sdist_holds_every_source_and_header(tmp_path):
    """The first sdist held no header (generated/*.h, runtime/c/*.h): installing it failed at once."""
    _run([sys.executable, "-m", "build", "--sdist", "--no-isolation", "--outdir", tmp_path, ROOT])
    (sdist,) = tmp_path.glob("navservo-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {name.split("/", 1)[1] for name in tar.getnames() if "/" in name}
    cmakelists = (ROOT / "CMakeLists.txt").read_text()
    listed = re.findall(r"(?:generated|runtime/c)/[\w.]+\.[ch]\b", cmakelists)
    needed = set(listed) | {"CMakeLists.txt", "pyproject.toml", "runtime/c/ext.c", "runtime/c/navservo.pc.in"}
    needed |= {str(p.relative_to(ROOT)) for p in (ROOT / "runtime/examples").glob("*.toml")}
    assert needed <= names, sorted(needed - names)
    assert not {n for n in names if n.startswith((".venv/", "build/", "navservo-out/"))}
