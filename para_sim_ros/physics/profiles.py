"""Model profiles: the complete sets of the inflation constants the paper does not give.

A profile (parameter ``model``) sets every constant in PROFILE_KEYS at once, so switching it
never leaves a mixed set; a constant given explicitly (config, ``--set``, a node parameter) is
the user's and wins over the profile. Both profiles share the paper's tables (D0, (CA)0, L0,
masses) and every non-inflation constant; they differ in how Eq. 5's argument is read and
where n comes from.

paper (the default)
    The paper's model (§2.2): Eq. 5 in the path distance S since line stretch, French's constant
    inflation distance S_m = n·D0 [25, 26]. n is the only constant fitted, and on V2 alone
    (the C-9 of Table 1 reaching full inflation at the experiment's 22.9 m/s, §2.3 / Fig. 4):
    ``studies.calibration.fit_v2`` finds n = 7.112, 11 % below Knacke's n ≈ 8 for solid flat
    circular canopies (REFERENCES.md).
fill_time
    Knacke's fill time t_f = n·D0/v_s, Eq. 5 in v_s·(t − t2): n = 8, his table's value for a
    solid flat circular canopy at infinite mass (NWC TP 6575 Table 5-6 as quoted,
    REFERENCES.md, *unverified*; the C-9 is flat circular and the paper names no other type).
    Nothing is fitted to the paper's claims.

Constants both profiles share, with their sources:

- S1/S_m = 0.5 (-): estimate. The paper gives no S1; half the inflation distance for the
  initial (mouth-opening, linear) stage of Eq. 5.
- (CA)s(S1)/(CA)0 = 0.05 (-): estimate. The linear stage carries a small share of the drag
  (the bag-stripped canopy's skirt, before the crown fills).
- k_a = 1.0 (-) in m_f = k_a·ρ·(2/3)·π·R_p³: RocketPy's porosity fit k_a = 1.068·(1 − 1.465p
  − ...) gives ≈ 1 at a porosity p ≈ 0.04 (REFERENCES.md).
- D_p/D0 = 0.7 (-): inflated projected diameter of a flat circular canopy (Knacke,
  REFERENCES.md, *unverified*).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

#: The registry names a profile sets: Eq. 5's argument and shape, and the added mass.
PROFILE_KEYS = (
    "parachute.inflation_law",
    "parachute.fill_constant",
    "parachute.initial_fill_fraction",
    "parachute.initial_drag_fraction",
    "parachute.added_mass_coefficient",
    "parachute.projected_diameter_ratio",
)

#: n of the paper profile, -: fitted to V2 alone (studies.calibration.fit_v2; test_validation
#: re-derives it). S_m = 7.112 × 8.5 = 60.5 m for the C-9, 83.2 m for the Section 3 canopy.
PAPER_FILL_CONSTANT = 7.112
#: n of the fill_time profile, -: Knacke's solid flat circular canopy (REFERENCES.md, unverified).
KNACKE_FLAT_CIRCULAR_N = 8.0
#: S1/S_m, -: estimate (see the module docstring), both profiles.
INITIAL_FILL_FRACTION = 0.5
#: (CA)s(S1)/(CA)0, -: estimate (see the module docstring), both profiles.
INITIAL_DRAG_FRACTION = 0.05
#: k_a, -: RocketPy's porosity fit at p ≈ 0.04 (REFERENCES.md), both profiles.
ADDED_MASS_COEFFICIENT = 1.0
#: D_p/D0, -: flat circular, inflated (Knacke, unverified), both profiles.
PROJECTED_DIAMETER_RATIO = 0.7

PROFILES: Mapping[str, Mapping[str, Any]] = MappingProxyType({
    "paper": MappingProxyType({
        "parachute.inflation_law": "distance",
        "parachute.fill_constant": PAPER_FILL_CONSTANT,
        "parachute.initial_fill_fraction": INITIAL_FILL_FRACTION,
        "parachute.initial_drag_fraction": INITIAL_DRAG_FRACTION,
        "parachute.added_mass_coefficient": ADDED_MASS_COEFFICIENT,
        "parachute.projected_diameter_ratio": PROJECTED_DIAMETER_RATIO,
    }),
    "fill_time": MappingProxyType({
        "parachute.inflation_law": "time",
        "parachute.fill_constant": KNACKE_FLAT_CIRCULAR_N,
        "parachute.initial_fill_fraction": INITIAL_FILL_FRACTION,
        "parachute.initial_drag_fraction": INITIAL_DRAG_FRACTION,
        "parachute.added_mass_coefficient": ADDED_MASS_COEFFICIENT,
        "parachute.projected_diameter_ratio": PROJECTED_DIAMETER_RATIO,
    }),
})
#: The profile a scenario that names none flies.
DEFAULT_PROFILE = "paper"
#: Claims each profile's constants were fitted to (calibration.json records them; their verdict
#: is "calibrated"): the paper profile's n on V2; the fill_time profile is fitted to nothing.
CALIBRATED_CLAIMS: Mapping[str, tuple[str, ...]] = MappingProxyType({"paper": ("V2",), "fill_time": ()})

