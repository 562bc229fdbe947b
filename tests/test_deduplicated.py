"""Issue 41: the contact-implicit transcription without waypoint 1's rows that repeat waypoint N's under the
periodicity (the default) has the optima of the full form: its optimum satisfies every row of the full one."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.solve import build_solver
from ernie_rws.transcription.contact_implicit import build_transcription

from conftest import solved
from problems import case

PER_WAYPOINT = ("friction_cone", "min_normal_force", "foot_height", "swing_clearance", "complementarity_height",
                "complementarity_knee", "thigh_angle", "shank_angle")


def _full_and_default(name: str):
    solver = build_solver(case(name))
    tr = solver.transcription
    return build_transcription(tr.config, tr.robot, tr.dyn, duplicates=True), tr


def test_the_default_drops_exactly_waypoint_ones_per_waypoint_rows():
    """Same variables and bounds; each per-waypoint group one waypoint shorter, eq. (10)'s slip by its 2 x 4 rows
    of waypoint 1; every other group as it was."""
    full, dedup = _full_and_default("wheel")
    N = full.config.N
    np.testing.assert_array_equal(full.lbx, dedup.lbx)
    size_full = {g.name: g.stop - g.start for g in full.groups}
    size = {g.name: g.stop - g.start for g in dedup.groups}
    assert set(size) == set(size_full)
    for name, n in size_full.items():
        if name in PER_WAYPOINT:
            assert size[name] == n * (N - 1) // N
        elif name == "complementarity_slip":
            assert size[name] == n - 8
        else:
            assert size[name] == n, name


@pytest.mark.parametrize("name", ["base", "wheel"])
def test_the_deduplicated_optimum_satisfies_every_row_of_the_full_form(name):
    """The default's optimum at N = 20 (built-in seed), evaluated in the full form's g at the final relaxation:
    every row within 1e-7 of its bounds (IPOPT's own tolerance on the constraints is 1e-8 after scaling), the
    dropped waypoint-1 rows included."""
    full, dedup = _full_and_default(name)
    result = solved(name)
    assert result.success
    x = dedup.pack(result.q, result.v, result.u, result.lam, result.h)
    p = full.parameters(0.9 * result.config.complementarity_tol, result.config)
    worst = max(full.violations(x, p).values())
    assert worst < 1e-7, full.violations(x, p)
    # and the dropped rows are not vacuous: at waypoint 1 the stance force is in its cone with load on it
    g = np.asarray(full.functions["g"](x, p)).ravel()
    grp = next(g_ for g_ in full.groups if g_.name == "min_normal_force")
    assert g[grp.start] >= full.config.lambda_min - 1e-7
