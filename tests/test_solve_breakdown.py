"""benchmarks/solve_breakdown.py: IPOPT's timing statistics read from a solve whose iterates they leave alone."""

from __future__ import annotations

import sys
from pathlib import Path

from ernie_rws.solve import solve_gait

from problems import FAST_N, case

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import solve_breakdown as bench  # noqa: E402


def test_the_breakdown_reads_ipopt_s_timers_of_a_solve_with_the_plain_solve_s_iterates():
    run = bench.run_once("wheel", FAST_N)
    plain = solve_gait(case("wheel"), wait=True)  # the same problem without the timing output, in this process
    assert plain.is_optimal() and run["success"] == "True"
    assert run["iterations"] == plain.iterations and run["c_et"] == plain.cost_of_transport
    assert run["linear"] > 0.0 and run["functions"] > 0.0 and run["rest"] > 0.0
    assert run["linear"] + run["functions"] < run["overall"] < run["wall"]
