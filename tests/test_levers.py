"""Issue 21's alternative forms (benchmarks/levers.py) are the package's NLP rearranged, not another problem."""

from __future__ import annotations

import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import model_of
from ernie_rws.seed import pendulum_seed
from ernie_rws.transcription import build_transcription

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import levers  # noqa: E402

CONFIG = ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18, N=20)


@pytest.fixture(scope="module")
def seeded():
    robot = model_of(CONFIG)
    tr = build_transcription(CONFIG, robot, build_dynamics(robot))
    s = pendulum_seed(CONFIG, robot)
    x = np.clip(tr.pack(s.q, s.v, s.u, s.lam, s.h), tr.lbx, tr.ubx)
    return tr, x, tr.parameters(1e-1, CONFIG)


def _objective(nlp, z, p) -> float:
    return float(ca.Function("f", [nlp["x"], nlp["p"]], [nlp["f"]])(z, p))


def _max_violation(form, z, p) -> float:
    g = np.asarray(ca.Function("g", [form.nlp["x"], form.nlp["p"]], [form.nlp["g"]])(z, p)).ravel()
    return float(max(np.max(form.lbg - g), np.max(g - form.ubg), np.max(form.lbx - z), np.max(z - form.ubx), 0.0))


def test_stagewise_form_has_the_full_forms_cost_and_constraints(seeded):
    """At the (periodic) built-in seed the stage-wise form returns the full form's point, its c_et and its largest
    constraint violation: it only reorders the NLP, carries h, E and waypoint 1 as states, and drops waypoint 1's
    rows that repeat waypoint N's."""
    tr, x, p = seeded
    sw = levers.build_stagewise(tr)
    z = sw.to_stagewise(x, p)
    assert np.allclose(sw.to_full(z, p), x, rtol=0.0, atol=1e-12)
    assert _objective(sw.nlp, z, p) == pytest.approx(_objective(tr.nlp, x, p), rel=1e-12)
    assert _max_violation(sw, z, p) == pytest.approx(_max_violation(tr, x, p), rel=1e-9)
    structure = sw.fatrop_structure()
    assert sum(structure["nx"]) + sum(structure["nu"]) == z.size
    assert sum(structure["ng"]) + sum(structure["nx"][1:]) == sw.lbg.size


def test_eliminated_form_has_the_full_forms_cost(seeded):
    """With v_i = (q_i - q_{i-1}) / h substituted, the seed (which satisfies eq. (3)) maps back to itself and keeps its c_et."""
    tr, x, p = seeded
    el = levers.build_eliminated(tr)
    y = el.to_eliminated(x)
    assert y.size == x.size - (tr.N - 1) * tr.layout.nv
    assert np.allclose(el.to_full(y), x, rtol=0.0, atol=1e-9)
    assert _objective(el.nlp, y, p) == pytest.approx(_objective(tr.nlp, x, p), rel=1e-9)


def test_deduplicated_form_drops_only_rows_that_repeat_waypoint_n(seeded):
    """Without waypoint 1's rows that mirror waypoint N's, the periodic seed keeps its cost and its largest violation."""
    tr, x, p = seeded
    dd = levers.build_deduplicated(tr)
    assert dd.lbg.size < tr.lbg.size
    assert _objective(dd.nlp, x, p) == pytest.approx(_objective(tr.nlp, x, p), rel=1e-12)
    assert _max_violation(dd, x, p) == pytest.approx(_max_violation(tr, x, p), rel=1e-9)
