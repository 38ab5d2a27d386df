"""ISA closed form against the ambiance reference."""

import numpy as np
import pytest
from ambiance import Atmosphere

from para_sim_ros.physics.atmosphere import (
    MAX_ALTITUDE,
    AtmosphereRangeError,
    check_altitude,
    density,
)


def test_density_matches_ambiance_to_1e4_over_0_to_11_km():
    h = np.linspace(-500.0, 11_000.0, 2301)
    ref = Atmosphere(h).density
    assert np.max(np.abs(density(h) / ref - 1.0)) < 1e-4


@pytest.mark.parametrize(("h", "rho"), [(0.0, 1.2250), (1000.0, 1.1117), (1850.0, 1.0218), (4000.0, 0.8193)])
def test_density_at_reference_points(h, rho):
    # REFERENCES.md: ICAO values to four digits.
    assert density(h) == pytest.approx(rho, abs=6e-5)


def test_density_drops_a_quarter_from_1000_to_4000_m():
    # Paper §3.2: "the air density drops by 25 % at 4000 m".
    assert 1.0 - density(4000.0) / density(1000.0) == pytest.approx(0.263, abs=0.005)


def test_altitude_outside_model_names_the_field():
    check_altitude(MAX_ALTITUDE, field="x")
    with pytest.raises(AtmosphereRangeError, match="aircraft.altitude"):
        check_altitude(MAX_ALTITUDE + 1.0, field="aircraft.altitude")


def test_the_kernels_density_table_matches_the_closed_form():
    from para_sim_ros.physics import dynamics

    h = np.linspace(-4999.0, 11_000.0, 200_001)
    table = np.array([dynamics.density(x) for x in h[::97]])
    exact = density(h[::97])
    assert np.max(np.abs(table / exact - 1.0)) < 1e-8
    assert dynamics.density(1000.0) == pytest.approx(density(1000.0), rel=1e-12)  # on a node: exact
