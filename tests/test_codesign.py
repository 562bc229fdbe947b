"""The wheel's gear ratio, co-designed with the gait (issue 20, item 6): the search on the envelope derivative
brackets its sign change and improves on the start (N = 20, limits following the motor).

Not asserted: that the end is a local minimum of c_et over the ratio. Measured (N = 20, 10 kg wheel, v* 0.18):
J*(N_r) has many branches; from the search's best (N_r 182, 0.051333) re-solves at 0.97 and 1.1 N_r ended at
0.0513285 and 0.050782, both below it."""

from __future__ import annotations

import pytest

from ernie_rws.cli import main
from ernie_rws.codesign import optimal_ratio
from ernie_rws.errors import ConfigError
from ernie_rws.parametric import WHEEL_MOTOR_RATIO, finite_difference
from ernie_rws.result import save_gait


def test_the_ratio_search_brackets_a_stationary_point_and_improves_on_the_start(wheel_gait):
    search = optimal_ratio(wheel_gait, rtol=0.05)  # a wide bracket: fewer solves in the fast tier
    best = search.best
    assert search.bracketed and best.cost_of_transport < wheel_gait.cost_of_transport
    lo = max((p for p in search.points if p.slope < 0), key=lambda p: p.ratio)
    hi = min((p for p in search.points if p.slope > 0), key=lambda p: p.ratio)
    assert hi.ratio / lo.ratio <= 1.05 + 1e-12 and best in (lo, hi)
    # the envelope derivative at the best point agrees with a central difference of its branch
    fd = finite_difference(best.result, WHEEL_MOTOR_RATIO, compiled=False)
    assert fd.derivative == pytest.approx(best.derivative, rel=1e-3)


def test_the_search_refuses_a_point_mass(point_mass_gait):
    with pytest.raises(ConfigError, match="robot.*wheel"):
        optimal_ratio(point_mass_gait)


def test_the_cli_refuses_a_point_mass_gait_naming_the_field(point_mass_gait, tmp_path, capsys):
    path = save_gait(point_mass_gait, tmp_path / "pm.npz")
    assert main(["codesign", str(path)]) == 2
    assert "result.config.robot='point-mass'" in capsys.readouterr().err
