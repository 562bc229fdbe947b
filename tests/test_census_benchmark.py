"""benchmarks/census.py: the census table of a store says where each configuration's best optimum was found,
and whether the seeds after the first 16 found a cheaper one."""

from __future__ import annotations

import dataclasses
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ernie_rws.studies.headline import run_headline_search
from ernie_rws.studies.store import ResultStore

import _fake_solve as fake

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import census as bench  # noqa: E402

SEEDS = 18  # two more than the committed report's 16


def test_the_census_table_names_the_seeds_of_the_best_optimum_and_what_the_later_seeds_gained(tmp_path):
    calls: dict[str, int] = {}

    def solve(config, seed=None):  # the fake optimiser; the last seed of each configuration finds a 10 % cheaper gait
        calls[config.key()] = n = calls.get(config.key(), 0) + 1
        result = fake.fake_solve(config, seed)
        return dataclasses.replace(result, cost_of_transport=result.cost_of_transport * (0.9 if n == SEEDS else 1.0))

    store = ResultStore(tmp_path / "store")
    with ThreadPoolExecutor(1) as pool:  # one thread: seeds solve in index order
        run_headline_search(store, quick=True, executor=pool, solve=solve, progress=False, seeds=SEEDS,
                            rate_rule="backward-euler", cases=("optimal",))
    out = tmp_path / "census.md"
    assert bench.main(["write", "--store", str(tmp_path / "store"), "--rules", "backward-euler", "--cases", "optimal",
                       "--quick", "--out", str(out)]) == 0
    text = out.read_text()
    assert "## Optimised under w_i = v_i" in text and "trapezoid rule" not in text
    assert "### optimal" in text and "### v* 0.18" not in text
    rows = [line for line in text.splitlines() if line.startswith("| optimal |")]
    assert len(rows) == 4, rows  # the point mass and the three wheels
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[2] == f"{SEEDS}/{SEEDS}" and cells[3] == "2"  # two distinct optima: 10 % apart
        assert cells[5] == str(SEEDS - 1)  # only the last seed reached the best
        assert cells[7] == "10.00 %"
