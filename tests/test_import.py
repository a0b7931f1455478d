"""The runtime is light: importing navservo never imports the symbolic toolchain."""

import subprocess
import sys


def test_import_does_not_load_sympy_casadi_dask_or_matplotlib():
    code = ("import sys, navservo, navservo.robot, navservo.robot_se3; "
            "heavy = [m for m in ('sympy', 'casadi', 'jinja2', 'mpmath', 'dask', 'distributed', 'matplotlib', "
            "'mujoco') if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
