"""Dryden turbulence: MIL-F-8785C intensities and scales, the process's variance and correlation, seeding."""

import numpy as np
import pytest

from para_sim_ros.cli import jump_result
from para_sim_ros.physics.parameters import ConfigError, Scenario
from para_sim_ros.physics.turbulence import FT, W20, dryden_low_altitude, gust_profile


def test_low_altitude_intensity_and_scale_follow_mil_f_8785c():
    w20 = W20["moderate"]
    assert w20 == pytest.approx(30 * 0.514444)
    sigma, scale = dryden_low_altitude(np.array([1000.0 * FT, 100.0 * FT, 5000.0 * FT]), w20=w20)
    # At 1,000 ft: 0.177 + 0.000823·1000 = 1, so σ_u = σ_w = 0.1·W20 and L_u = 1,000 ft.
    assert sigma[0] == pytest.approx(0.1 * w20) and scale[0] == pytest.approx(1000.0 * FT)
    b = 0.177 + 0.000823 * 100.0
    assert sigma[1] == pytest.approx(0.1 * w20 / b ** 0.4) and scale[1] == pytest.approx(100.0 / b ** 1.2 * FT)
    assert scale[2] == pytest.approx(1750.0 * FT) and sigma[2] == pytest.approx(0.1 * w20)


def test_gusts_have_the_dryden_variance_and_correlation():
    z = np.arange(400.0, 1400.0, 5.0)  # above 1,000 ft: σ and L constant, the process stationary
    sigma, scale = dryden_low_altitude(z, w20=W20["light"])
    runs = np.array([gust_profile(z, level="light", rng=np.random.default_rng(i))[0] for i in range(400)])
    assert np.var(runs) == pytest.approx(sigma[-1] ** 2, rel=0.05)
    lag = int(round(scale[-1] / 5.0))
    rho = np.mean(runs[:, 40:-lag] * runs[:, 40 + lag:]) / np.var(runs)
    assert rho == pytest.approx(np.exp(-lag * 5.0 / scale[-1]), abs=0.05)


def test_gusts_are_seeded_and_change_the_drift():
    base = {"stick.masses": [90.0, 90.0], "aircraft.altitude": 500.0, "wind.speed": 5.0}
    a, _ = jump_result(Scenario.from_values({**base, "wind.turbulence": "moderate", "wind.seed": 1}))
    b, _ = jump_result(Scenario.from_values({**base, "wind.turbulence": "moderate", "wind.seed": 1}))
    c, _ = jump_result(Scenario.from_values({**base, "wind.turbulence": "moderate", "wind.seed": 2}))
    calm, _ = jump_result(Scenario.from_values(base))
    assert a == b
    xs = [r["jumpers"][0]["landing_x"] for r in (a, c, calm)]
    assert len({round(x, 3) for x in xs}) == 3
    assert abs(xs[0] - xs[2]) < 200.0  # gusts of σ ≈ 1.5 m/s over ~100 s aloft: metres to tens of metres


def test_unknown_turbulence_level_is_refused():
    with pytest.raises(ConfigError, match="wind.turbulence"):
        Scenario.from_values({"wind.turbulence": "storm"})
