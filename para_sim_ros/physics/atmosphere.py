"""ICAO/ISA standard atmosphere, troposphere closed form, vectorised for the RK4 loop.

The maintained library ``ambiance`` (ICAO 1993) is the reference; it costs about
250 µs a call, so the loop uses the closed form below, tested against it to 1e-4.
"""

from __future__ import annotations

import numpy as np

#: Standard gravity g0, m/s² (ICAO 1993; also used as g in the equations of motion).
G0 = 9.80665
#: Sea-level standard temperature T0, K (ICAO 1993).
T0 = 288.15
#: Sea-level standard density rho0, kg/m³ (ICAO 1993).
RHO0 = 1.225
#: Tropospheric temperature lapse rate L, K/m (ICAO 1993).
LAPSE = 0.0065
#: Specific gas constant of dry air R, J/(kg·K) (ICAO 1993: 287.05287).
R_AIR = 287.05287
#: Earth radius used for geopotential altitude r0, m (ICAO 1993: 6356766).
EARTH_RADIUS = 6_356_766.0
#: Lowest geometric altitude the model covers, m above MSL (ICAO table starts at -5 km).
MIN_ALTITUDE = -5000.0
#: Highest geometric altitude the closed form covers: tropopause at 11 km geopotential, m.
MAX_ALTITUDE = EARTH_RADIUS * 11_000.0 / (EARTH_RADIUS - 11_000.0)

_EXPONENT = G0 / (R_AIR * LAPSE) - 1.0


class AtmosphereRangeError(ValueError):
    """An altitude lies outside the troposphere model (MIN_ALTITUDE..MAX_ALTITUDE)."""


def density(altitude_msl: float | np.ndarray) -> float | np.ndarray:
    """Air density rho, kg/m³, at geometric altitude above mean sea level, m.

    ISA troposphere: T = T0 - L·H with H = r0·h/(r0 + h) the geopotential altitude,
    rho = rho0·(T/T0)^(g0/(R·L) - 1). Valid for MIN_ALTITUDE <= h <= MAX_ALTITUDE; the
    loop does not check (a landed jumper never goes below 0 m above the drop zone). Plain
    arithmetic on a float or an array, so the compiled kernel uses this very function.
    """
    h = altitude_msl
    geopotential = EARTH_RADIUS * h / (EARTH_RADIUS + h)
    return RHO0 * (1.0 - LAPSE * geopotential / T0) ** _EXPONENT


def check_altitude(altitude_msl: float, *, field: str) -> None:
    """Raise AtmosphereRangeError naming ``field`` if the altitude is outside the model."""
    if not MIN_ALTITUDE <= altitude_msl <= MAX_ALTITUDE:
        raise AtmosphereRangeError(
            f"{field}: {altitude_msl:g} m above MSL is outside the ISA troposphere model "
            f"[{MIN_ALTITUDE:g}, {MAX_ALTITUDE:.0f}] m"
        )
