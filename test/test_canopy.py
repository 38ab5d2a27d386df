"""Eq. 5 drag area, added mass and the deploying mass distribution."""

import numpy as np
import pytest

from para_sim_ros.physics import canopy
from para_sim_ros.physics.parameters import Scenario


@pytest.fixture
def chute():
    return Scenario.load().parachute


def _eq5(c, s):
    return canopy.drag_area_eq5(np.asarray(s, float), k1=c.k1, s1=c.initial_fill_distance, sm=c.fill_distance,
                                beta=c.beta, ca0=c.drag_area)


def test_eq5_is_continuous_at_s1_and_sm(chute):
    eps = 1e-9
    for s in (chute.initial_fill_distance, chute.fill_distance):
        left, right = _eq5(chute, s - eps), _eq5(chute, s + eps)
        assert right == pytest.approx(left, abs=1e-6)
    assert _eq5(chute, chute.fill_distance + 10.0) == chute.drag_area
    assert _eq5(chute, 0.0) == 0.0


def test_eq5_is_monotone_and_its_slope_is_the_derivative(chute):
    s = np.linspace(0.0, chute.fill_distance * 0.999, 400)
    ca = _eq5(chute, s)
    assert np.all(np.diff(ca) > 0)
    slope = canopy.filling_drag_area_slope(s, k1=chute.k1, s1=chute.initial_fill_distance, beta=chute.beta)
    numeric = np.gradient(ca, s)
    assert np.allclose(slope[2:-2], numeric[2:-2], rtol=1e-3, atol=1e-6)


def test_added_mass_hemisphere_and_slope():
    rho, d0, ratio = 1.225, 10.0, 0.7
    full = canopy.added_mass(np.array(50.0), rho, ca0=50.0, d0=d0, dp_ratio=ratio, k_a=1.0)
    r = ratio * d0 / 2
    assert full == pytest.approx(rho * 2 / 3 * np.pi * r**3)
    ca = np.linspace(1.0, 50.0, 100)
    h = 1e-5
    m_plus = canopy.added_mass(ca + h, rho, ca0=50.0, d0=d0, dp_ratio=ratio, k_a=1.0)
    m_minus = canopy.added_mass(ca - h, rho, ca0=50.0, d0=d0, dp_ratio=ratio, k_a=1.0)
    dm = canopy.added_mass_slope(ca, rho, ca0=50.0, d0=d0, dp_ratio=ratio, k_a=1.0)
    assert np.allclose(dm, (m_plus - m_minus) / (2 * h), rtol=1e-6)


def test_deployed_mass_integrates_the_linear_density():
    ell = np.linspace(0.0, 8.0, 2001)
    rho_l = canopy.linear_density(ell, canopy_mass=6.0, length=8.0)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (rho_l[1:] + rho_l[:-1]) * np.diff(ell))])
    assert np.allclose(integral, canopy.deployed_mass(ell, canopy_mass=6.0, length=8.0), atol=1e-6)
    assert canopy.deployed_mass(np.array(8.0), canopy_mass=6.0, length=8.0) == pytest.approx(6.0)
    assert np.all(np.diff(rho_l) > 0)  # largest at the canopy end
