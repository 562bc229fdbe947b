"""Real solves give the same store with 1 worker and with 2: the passes of a reproduction do not depend on
the number of workers, nor on which task ran first, nor on which process solved on CasADi's virtual machine
and which on the compiled library (the first run compiles in the background, the second loads the library).

Shown on the smallest plan that has every ingredient of the property: three chains (the point mass and two
wheels of Fig. 5, at two speeds, on the fast tier's N = 20: the property does not depend on the grid) that two
workers share out, then the ordering pass,
whose cross seeds read the other chains' results. The quick reproduction itself runs once
(``test_report.py``); the scheduling of every pass is checked with fake solves in the fast tier
(``test_execution.py``)."""

from __future__ import annotations

import math

import pytest

from ernie_rws.studies.ordering import ORDERING_RTOL
from ernie_rws.studies.paper import FIG6_SPEED, fig5
from ernie_rws.studies.reproduce import Plan, run_passes
from ernie_rws.studies.storage.store import ResultStore
from ernie_rws.studies.study import Study

from problems import FAST_N

LABELS = ("10 kg point mass", "10 kg RWS, 0 % regeneration", "10 kg RWS, 100 % regeneration")


def small_plan() -> Plan:
    quick = fig5(quick=True, N=FAST_N)
    study = Study(quick.name, quick.axis, (0.14, FIG6_SPEED), tuple(quick.case(label) for label in LABELS), quick.title)
    return Plan([study], [], [], (), quick=True, parts=frozenset({"paper"}))


def snapshot(store: ResultStore) -> dict[str, tuple]:
    """Per stored point: converged or not, its status, c_et, and the seeds every pass tried, in order."""
    out = {}
    for record in store.records():
        key = record["key"]
        result = store.get(key, infeasible=True)
        seeds = tuple(str(a.get("seed", "")) for a in record.get("attempts", []))
        out[key] = (bool(record.get("success")), record.get("status"), None if result is None else result.cost_of_transport, seeds)
    return out


@pytest.mark.slow
@pytest.mark.timeout(2400)
def test_a_small_reproduction_stores_the_same_optima_with_one_worker_and_with_two(tmp_path):
    plan = small_plan()
    assert len(plan.chains()) == 3 and sum(map(len, plan.chains())) == 6
    runs = {}
    for workers in (1, 2):
        store = ResultStore(tmp_path / f"workers-{workers}")
        report = run_passes(plan, store, workers=workers, progress=False)
        assert not report.errors, report.errors
        runs[workers] = snapshot(store)
    one, two = runs[1], runs[2]
    assert sorted(one) == sorted(two) and len(one) == 6
    for key in one:
        (ok1, status1, cet1, seeds1), (ok2, status2, cet2, seeds2) = one[key], two[key]
        assert (ok1, status1, seeds1) == (ok2, status2, seeds2), key
        assert len(seeds1) >= 2, (key, seeds1)  # the chain's solve and at least one cross seed of the ordering pass
        if ok1:
            # the store's own resolution of "the same cost" (the orderings'); VM and compiled differ in the last bits
            assert math.isclose(cet1, cet2, rel_tol=ORDERING_RTOL), (key, cet1, cet2)
    assert all(v[0] for v in one.values()), {k: v[1] for k, v in one.items()}
