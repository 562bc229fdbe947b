"""IPOPT's banner ("This program contains Ipopt ...") is not printed: every worker of a sweep is a fresh
process, and each printed it once. The options every solve starts from (``ProblemConfig.ipopt_options``)
carry ``sb = yes``; the banner is written to the C stdout, so the solves run in subprocesses."""

from __future__ import annotations

import subprocess
import sys

BANNER = "This program contains Ipopt"
SCRIPT = """
import casadi as ca
from ernie_rws.config import ProblemConfig
opts = {{f"ipopt.{{k}}": v for k, v in ProblemConfig().ipopt_options().items()}}
{drop}
x = ca.SX.sym("x")
solver = ca.nlpsol("s", "ipopt", {{"x": x, "f": (x - 1) ** 2}}, opts)
print("x*", float(solver(x0=0)["x"]))
"""


def _run(drop: str = "") -> str:
    out = subprocess.run([sys.executable, "-c", SCRIPT.format(drop=drop)], capture_output=True, text=True, timeout=120, check=True)
    return out.stdout


def test_the_solver_options_silence_the_banner():
    """A solve with the package's options prints its result and no banner; without ``sb`` the banner shows (the check can fail)."""
    quiet = _run()
    assert "x* 1.0" in quiet
    assert BANNER not in quiet
    assert BANNER in _run('opts.pop("ipopt.sb")')
