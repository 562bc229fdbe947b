"""benchmarks/census.py: the census table of a store says where each configuration's best optimum was found,
and whether the seeds after the first 16 found a cheaper one."""

from __future__ import annotations

import dataclasses
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ernie_rws import errors as bench_errors
from ernie_rws.studies.headline import run_headline_search
from ernie_rws.studies.storage.store import ResultStore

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


def test_the_hybrid_census_solves_one_seed_per_distinct_optimum_resumes_and_reports_the_reduction(tmp_path):
    """``census.py hybrid`` re-solves each distinct optimum of every rule's search on the hybrid transcription
    (the point mass also from the wheels' optima, the wheel dropped), stores each result as a seed of the hybrid
    search, solves nothing again on a re-run, and ``write --hybrid`` tabulates the hybrid optima."""
    store = ResultStore(tmp_path / "store")
    rules = ("trapezoid", "backward-euler")
    for rule in rules:
        with ThreadPoolExecutor(1) as pool:
            run_headline_search(store, quick=True, executor=pool, solve=fake.fake_solve, progress=False, seeds=3,
                                rate_rule=rule, cases=("optimal",))
    calls = []

    def hybrid_solve(config, seed):  # converges 10 % below its seed, except from the point mass's w_i = v_i optimum
        calls.append((config.key(), seed.config.key(), tuple(seed.coordinate_names)))
        failed = not config.has_wheel and seed.config.rate_rule == "backward-euler" and seed.config.robot == "point-mass"
        points = fake.make_result(config.replace(transcription="contact-implicit", N=2 * config.N + 1))  # 2 N + 1 hybrid points
        result = dataclasses.replace(points, config=config, cost_of_transport=0.9 * seed.cost_of_transport,
                                     success=not failed, status=fake.INFEASIBLE_STATUS if failed else "Solve_Succeeded")
        if not config.has_wheel:  # a point-mass gait has no wheel coordinate
            keep = [j for j, n in enumerate(result.coordinate_names) if n != "wheel"]
            result = dataclasses.replace(result, q=result.q[:, keep], v=result.v[:, keep], u=result.u[:, :4],
                                         coordinate_names=tuple(result.coordinate_names[j] for j in keep),
                                         actuator_names=result.actuator_names[:4])
        return result

    variants = list(zip(*(bench.by_case(True, r)["optimal"] for r in rules), strict=True))
    wheels = [i.config for v in variants[1:] for i in v]
    pm = [i.config for i in variants[0]]
    from ernie_rws.solve import hybrid_config
    from ernie_rws.studies.refinement import refine_search

    target = hybrid_config(pm[0], 4)
    assert refine_search(store, pm, 4, cross=wheels, solve=hybrid_solve) == {target.key(): 2 + len(wheels)}
    assert all("wheel" not in names for key, _, names in calls if key == target.key())  # the wheels' optima, wheel dropped
    labels = [r["seed"]["label"] for r in store.search_records(target)]
    assert labels == [f"census:{c.key()}:0" for c in (*pm, *wheels)]  # one distinct optimum each (the fake's), its first seed
    summary = bench.search_summary(store, target)
    assert (summary.n_seeds, summary.n_converged) == (2 + len(wheels), 1 + len(wheels))  # the failed solve is kept, not an optimum
    assert refine_search(store, pm, 4, cross=wheels, solve=hybrid_solve) == {target.key(): 0}  # resumed: nothing solved again
    n = len(calls)
    for variant in variants[1:]:
        refine_search(store, [i.config for i in variant], 4, solve=hybrid_solve)
    assert len(calls) == n + 2 * (len(variants) - 1)
    try:
        refine_search(store, [pm[0], wheels[0]], 4, solve=hybrid_solve)
    except bench_errors.ConfigError as exc:
        assert "sources" in str(exc)
    else:
        raise AssertionError("two hybrid problems were accepted")
    out = tmp_path / "census.md"
    assert bench.main(["write", "--store", str(tmp_path / "store"), "--rules", ",".join(rules), "--cases", "optimal",
                       "--quick", "--hybrid", "4", "--out", str(out)]) == 0
    text = out.read_text()
    section = text[text.index("## On the hybrid transcription (N_h = 4)"):]
    rows = [line for line in section.splitlines() if line.startswith("| 10 kg")]
    assert len(rows) == 4, rows
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    assert cells[0][1] == f"{1 + len(wheels)}/{2 + len(wheels)}"
    best_pm = float(cells[0][3])
    for row in cells[1:]:
        assert row[1] == "2/2"
        assert row[6] == f"{100 * (best_pm - float(row[3])) / best_pm:.1f} %"


def test_the_claims_take_the_cheaper_of_the_reports_optimum_and_the_census_best(tmp_path):
    """``write --index``: per searched configuration the report's kept c_et (a store's index.csv), the census's
    best and the cheaper of the two, and each wheel's reduction from the report's optima and from the kept ones."""
    store = ResultStore(tmp_path / "store")
    with ThreadPoolExecutor(1) as pool:
        run_headline_search(store, quick=True, executor=pool, solve=fake.fake_solve, progress=False, seeds=2,
                            rate_rule="trapezoid", cases=("optimal",))
    items = bench.by_case(True, "trapezoid")["optimal"]
    census = [bench.search_summary(store, i.config).best_cost for i in items]
    # the report kept a dearer point mass (the census found a cheaper one), a cheaper first wheel, no second wheel
    report = {items[0].config.key(): 1.5 * census[0], items[1].config.key(): 0.5 * census[1],
              items[3].config.key(): census[3]}
    index = tmp_path / "index.csv"
    with index.open("w", encoding="utf-8", newline="") as f:
        f.write("key,success,cost_of_transport\n")
        f.writelines(f"{k},True,{c!r}\n" for k, c in report.items())
        f.write(f"{items[2].config.key()},False,\n")  # an unconverged record is not an optimum
    out = tmp_path / "census.md"
    assert bench.main(["write", "--store", str(store.root), "--rules", "trapezoid", "--cases", "optimal", "--quick",
                       "--index", str(index), "--out", str(out)]) == 0
    text = out.read_text()
    section = text[text.index("## The claims at the searched configurations"):]
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in section.splitlines()
             if line.startswith("| the trapezoid")]
    assert [c[2] for c in cells] == [i.label for i in items]
    kept = [min(report.get(i.config.key(), math.inf), c) for i, c in zip(items, census)]
    for n, row in enumerate(cells):
        assert row[3] == (f"{report[items[n].config.key()]:.5f}" if items[n].config.key() in report else "-")
        assert row[4] == f"{census[n]:.5f}" and row[5] == f"{kept[n]:.5f}"
    assert kept[0] == census[0] and kept[1] == report[items[1].config.key()]
    for n, row in enumerate(cells[1:], start=1):
        assert row[7] == f"{100 * (kept[0] - kept[n]) / kept[0]:.1f} %"
    assert cells[1][6] == f"{100 * (1.5 * census[0] - 0.5 * census[1]) / (1.5 * census[0]):.1f} %"
    assert cells[2][6] == "-"  # no converged report optimum for that wheel
