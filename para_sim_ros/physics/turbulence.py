"""Dryden turbulence (MIL-F-8785C §3.7 / MIL-HDBK-1797 low-altitude form) as a frozen gust profile.

A descending parachutist traverses the air mostly vertically, so the turbulence it meets is
modelled as a field frozen in time and sampled along height (Taylor's hypothesis): each
horizontal gust component is a first-order Gauss-Markov process in height whose spectrum is
the Dryden longitudinal form Φ(Ω) = σ²·(2L/π)/(1 + (LΩ)²), with the low-altitude intensity
σ(h) and scale L(h) of MIL-F-8785C. The gusts are added to the mean wind table the kernel reads.

Stated simplifications: the lateral component uses the longitudinal (first-order) form as well
(the specification's lateral form is second order, same variance and scale); the vertical
component is left out (the kernel's wind is horizontal); above 2,000 ft the specification reads
σ from its probability-of-exceedance chart, here the 1,000 ft intensity (0.1·W20) is held and
the scale is 1,750 ft, linear between 1,000 and 2,000 ft.
"""

from __future__ import annotations

import numpy as np

from para_sim_ros.physics.jit import compiled

#: Metres per foot (exact, international foot).
FT = 0.3048
#: Wind speed at 20 ft, W20, per turbulence level, m/s: 15, 30, 45 kt (MIL-F-8785C §3.7.2.1,
#: low-altitude model: light, moderate, severe).
W20 = {"light": 15 * 0.514444, "moderate": 30 * 0.514444, "severe": 45 * 0.514444}
#: Turbulence levels a scenario may name (none: no gusts).
LEVELS = ("none", *W20)
#: Heights at which the gust profile is tabulated, m apart: a fifth of the smallest scale used
#: (L ≥ 36 m below 5 m), so the exact AR(1) discretisation resolves the spectrum.
GUST_STEP = 5.0
#: Lowest height of the low-altitude formulas, ft (MIL-F-8785C defines them from 10 ft).
MIN_HEIGHT_FT = 10.0
#: Scale of the medium/high-altitude model, ft (MIL-F-8785C: L_u = L_v = 1,750 ft above 2,000 ft).
HIGH_SCALE_FT = 1750.0


def dryden_low_altitude(h: np.ndarray, *, w20: float) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal gust intensity σ_u = σ_v (m/s) and scale L_u = L_v (m) at heights h (m).

    MIL-F-8785C low altitude (h in ft, 10 ≤ h ≤ 1000): σ_w = 0.1·W20,
    σ_u/σ_w = 1/(0.177 + 0.000823·h)^0.4, L_u = h/(0.177 + 0.000823·h)^1.2; above 1,000 ft
    σ is held at its 1,000 ft value and L rises linearly to 1,750 ft at 2,000 ft, then stays.
    """
    hf = np.clip(np.asarray(h, dtype=float) / FT, MIN_HEIGHT_FT, None)
    low = np.minimum(hf, 1000.0)
    base = 0.177 + 0.000823 * low
    sigma = 0.1 * w20 / base ** 0.4
    scale_ft = np.where(hf <= 1000.0, low / base ** 1.2,
                        1000.0 + (HIGH_SCALE_FT - 1000.0) * np.clip((hf - 1000.0) / 1000.0, 0.0, 1.0))
    return sigma, scale_ft * FT


def gust_profile(z: np.ndarray, *, level: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """East and north gusts (m/s) at heights z (m, ascending): one frozen Dryden realisation.

    Each component is unit-variance AR(1) in height with the local correlation exp(-Δz/L(z))
    (the exact discretisation of the first-order Dryden process), scaled by σ(z). Draws 2·len(z)
    normals from rng, so a run's gusts depend only on its seed.
    """
    if level not in W20:
        raise ValueError(f"turbulence level must be one of {', '.join(W20)}, got {level!r}")
    sigma, scale = dryden_low_altitude(z, w20=W20[level])
    xi = rng.standard_normal((2, z.size))
    unit = _ar1(np.exp(-np.diff(z) / scale[1:]), xi)
    return sigma * unit[0], sigma * unit[1]


@compiled(errors="python")
def _ar1(phi: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Unit-variance AR(1) rows: x_0 = ξ_0, x_i = φ_i·x_{i-1} + sqrt(1 − φ_i²)·ξ_i (compiled: a loop in height)."""
    out = np.empty_like(xi)
    for r in range(xi.shape[0]):
        out[r, 0] = xi[r, 0]
        for i in range(1, xi.shape[1]):
            out[r, i] = phi[i - 1] * out[r, i - 1] + np.sqrt(1.0 - phi[i - 1] ** 2) * xi[r, i]
    return out


def gust_heights(top: float) -> np.ndarray:
    """Heights (m) of a gust profile from the ground to 50 m above `top`, every GUST_STEP."""
    return np.arange(0.0, top + 50.0 + GUST_STEP, GUST_STEP)
