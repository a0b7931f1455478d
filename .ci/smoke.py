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
