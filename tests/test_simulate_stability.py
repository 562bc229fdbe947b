"""The walking controller's stride map: Floquet multipliers inside the unit circle for the optimal point-mass gait."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.simulate.stability import floquet_multipliers

from conftest import solved
from problems import PAPER_N


@pytest.mark.slow
def test_point_mass_optimum_is_an_asymptotically_stable_walk():
    """At the closed loop's fixed point every Floquet multiplier of the stride map has modulus below 1, and the
    section removes one direction (a multiplier near 0); the fixed point repeats itself to within its perturbation scale."""
    result = floquet_multipliers(solved("point_mass_optimal", PAPER_N))
    moduli = np.abs(result.multipliers)
    assert moduli.max() < 1.0, result.multipliers
    assert moduli.min() < 0.05
    assert result.residual < 0.05  # [rad, rad/s]: inf-norm of P(x*) - x*, against rates of order 1 rad/s
    assert result.jacobian.shape == (len(result.coordinates),) * 2
