"""The walking controller's stride map: Floquet multipliers inside the unit circle for the optimal point-mass gait,
by Newton and central differences and by least-squares fits of the stride map, which agree where the map is smooth."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.simulate.stability import floquet_multipliers, regression_multipliers

from conftest import solved
from problems import PAPER_N


@pytest.mark.slow
def test_point_mass_optimum_is_an_asymptotically_stable_walk():
    """At the closed loop's fixed point every Floquet multiplier of the stride map has modulus below 1, and the
    section removes one direction (a multiplier near 0); the fixed point repeats itself to within its perturbation scale.
    The least-squares fit of the same stride map at the finite differences' step says the same: its bootstrap interval
    of the largest modulus is inside the unit circle, and the two estimates agree within their uncertainties."""
    gait = solved("point_mass_optimal", PAPER_N)
    result = floquet_multipliers(gait)
    moduli = np.abs(result.multipliers)
    assert moduli.max() < 1.0, result.multipliers
    assert moduli.min() < 0.05
    assert result.residual < 0.05  # [rad, rad/s]: inf-norm of P(x*) - x*, against rates of order 1 rad/s
    assert result.jacobian.shape == (len(result.coordinates),) * 2

    fit = regression_multipliers(gait, scales=(1.0,)).fits[0]
    assert fit.falls == 0
    assert fit.modulus_ci[1] < 1.0, fit.modulus_ci  # stable by the fit as well, its whole interval inside the circle
    # the two estimates agree within their own uncertainties: the fit's interval and the quotients' change from h to
    # h/4 (they are taken about different points too: the fit about the settled state, the quotients about Newton's)
    both = (fit.modulus_ci[1] - fit.modulus_ci[0]) + abs(result.max_modulus - result.max_modulus_fine)
    assert abs(fit.max_modulus - result.max_modulus) <= both, (fit.max_modulus, fit.modulus_ci, result.max_modulus,
                                                                result.max_modulus_fine)
