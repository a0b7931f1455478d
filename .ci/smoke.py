"""The smoke check of an installed navservo (sdist or wheel, no extras): the README's first API block, as a
new user pastes it, then its results checked."""

import re
import sys
from pathlib import Path

import numpy as np

import navservo as nv

readme = Path(sys.argv[1]).read_text()
block = re.search(r"^```python\n(.*?)^```", readme, re.M | re.S).group(1)
names: dict = {"__name__": "__main__"}
exec(compile(block, "README.md (first python block)", "exec"), names)
assert names["tr"].reason == "converged", names["tr"].reason
assert names["servo"].status == "ok" and np.linalg.norm(names["q"] - names["ctrl"].goal) < 1e-3
assert "site-packages" in nv.__file__, f"not the installed package: {nv.__file__}"
print(f"navservo {nv.__version__} from {nv.__file__}: the README's first API block runs")

# The command line of a bare install: it runs, and a command that needs an extra says so in one line.
import subprocess  # noqa: E402

exe = Path(sys.executable).with_name("navservo")
version = subprocess.run([exe, "--version"], capture_output=True, text=True)
assert version.returncode == 0 and version.stdout.strip() == f"navservo {nv.__version__}", version
demo = subprocess.run([exe, "demo", "--out", "smoke-out"], capture_output=True, text=True)
assert demo.returncode == 2 and "navservo[plot]" in demo.stderr and len(demo.stderr.strip().splitlines()) == 1, demo
print("the command line of a bare install: --version runs, demo asks for navservo[plot]")
