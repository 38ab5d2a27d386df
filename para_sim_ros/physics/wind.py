"""The wind the air moves with: profiles of DESIGN §8 tabulated for the kernel's lookup.

Directions are meteorological (the wind blows FROM `direction`, degrees true); the table
the kernel reads holds east and north components (m/s) against height above the drop zone
(m), interpolated linearly and held constant beyond its ends (``dynamics.wind_at``).
Profiles: constant; power law u = u_ref·(z/z_ref)^α (α ≈ 1/7 over open terrain);
log law u = u_ref·ln(z/z0)/ln(z_ref/z0); both held at their WIND_FLOOR value below it; a sounding
table (YAML rows or CSV).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.turbulence import gust_heights, gust_profile

#: Fastest wind any profile may give at a height the stick reaches, m/s: a jet-stream core
#: (about 100 m/s at 9-12 km, WMO) and no wind a stick is dropped in. A sounding row above it
#: is refused, and so is a law that extrapolates past it (a power law from 1e-9 m gave 10^5 m/s).
MAX_WIND_SPEED = 100.0
#: The log law's reference height must exceed the roughness length by this factor (ln(z_ref/z0)
#: divides the speed: at z_ref = z0 it is 0).
LOG_LAW_MIN_RATIO = 1.01

#: Largest CSV sounding read, bytes (a sounding is a few hundred rows).
MAX_TABLE_BYTES = 1 << 20
#: Height below which the power and log laws are held constant, m. Their z → 0 limit has an
#: unbounded shear (the power law's dw/dz ~ α·u/z) that no coarse step can cross: a light
#: jumper stepping 0.5 s through the last 5 cm gained 600 m/s of air speed. The laws describe the
#: surface layer above the roughness elements, not the last metres (engineering choice; a
#: canopy descending at 5 m/s spends 0.4 s below it).
WIND_FLOOR = 2.0
#: Heights (m) at which the power and log laws are tabulated below 200 m, then every 25 m.
_NEAR_GROUND = np.geomspace(WIND_FLOOR, 200.0, 40)

WindTable = tuple[np.ndarray, np.ndarray, np.ndarray]
#: Several tables on shared heights: (heights (M,) m, east (T, M), north (T, M) m/s); each jumper
#: flies in one row (the runs of a Monte Carlo batch, each with its own wind).
WindSet = tuple[np.ndarray, np.ndarray, np.ndarray]


def as_set(wind: WindTable | WindSet | None) -> WindSet:
    """A table, a set of tables or calm (None) as a contiguous WindSet; raises ValueError if malformed."""
    if wind is None:
        return np.zeros(0), np.zeros((1, 0)), np.zeros((1, 0))
    wz = np.ascontiguousarray(wind[0], dtype=float)
    we, wn = (np.ascontiguousarray(np.atleast_2d(w), dtype=float) for w in wind[1:])
    if wz.ndim != 1 or we.shape != wn.shape or we.shape[1] != wz.size or np.any(np.diff(wz) <= 0.0):
        raise ValueError("wind table: heights must increase and every row needs east and north")
    return wz, we, wn


#: ``buckets``: at least this many buckets per height interval, and as many as the table's
#: closest two heights need to fall in different buckets (so ``dynamics.wind_at`` takes a step
#: or two from any bucket), up to MAX_BUCKETS_PER_INTERVAL per interval (a very uneven table is
#: then stepped through: slower, never wrong).
BUCKETS_PER_INTERVAL = 4
MAX_BUCKETS_PER_INTERVAL = 64


def buckets(wz: np.ndarray) -> np.ndarray:
    """Where ``dynamics.wind_at`` starts looking: (B,) int64, one per uniform bucket of [wz[0], wz[-1]].

    Entry b is the interval (np.searchsorted(wz, edge) - 1, clipped to the table) at bucket b's
    lower edge; wind_at steps from there to z's own interval, so the answer is the binary
    search's whatever the rounding of the bucket. A table of fewer than two heights needs none.
    """
    k = wz.size
    if k < 2:
        return np.zeros(1, dtype=np.int64)
    span, closest = float(wz[-1] - wz[0]), float(np.min(np.diff(wz)))
    nb = int(min(max(BUCKETS_PER_INTERVAL * (k - 1), math.ceil(span / closest)), MAX_BUCKETS_PER_INTERVAL * (k - 1)))
    edges = wz[0] + span * (np.arange(nb) / nb)
    out: np.ndarray = np.clip(np.searchsorted(wz, edges) - 1, 0, k - 2).astype(np.int64)
    return out


def at_rows(wind: WindSet, rows: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(2, n) wind (east, north), m/s, of table rows[i] at height z[i] (m): the kernel's lookup, vectorised."""
    wz, we, wn = wind
    z = np.asarray(z, dtype=float)
    if not wz.size:
        return np.zeros((2, z.size))
    if wz.size == 1:
        return np.array([we[rows, 0], wn[rows, 0]])
    i = np.clip(np.searchsorted(wz, z) - 1, 0, wz.size - 2)
    f = np.clip((z - wz[i]) / (wz[i + 1] - wz[i]), 0.0, 1.0)
    return np.array([we[rows, i] + f * (we[rows, i + 1] - we[rows, i]),
                     wn[rows, i] + f * (wn[rows, i + 1] - wn[rows, i])])


def components(speed: np.ndarray | float, from_deg: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """(east, north) m/s of a wind of `speed` m/s blowing FROM `from_deg` degrees true."""
    a = np.radians(from_deg)
    return -np.asarray(speed) * np.sin(a), -np.asarray(speed) * np.cos(a)


def at(table: WindTable | None, z: float | np.ndarray) -> np.ndarray:
    """(2,) or (2, n) wind (east, north), m/s, at heights z (m) of a table (None: calm)."""
    if table is None or not table[0].size:
        return np.zeros((2, *np.shape(z)))
    wz, we, wn = table
    return np.array([np.interp(z, wz, we), np.interp(z, wz, wn)])


def ground_velocity(table: WindTable | None, *, speed: float, along: np.ndarray, z: float) -> np.ndarray:
    """(2,) ground velocity (east, north), m/s, of an aircraft at height z (m) flying `speed` m/s along `along`.

    Its airspeed along the unit vector `along` plus the wind there: it holds its heading, it does not crab.
    """
    ground: np.ndarray = speed * along + at(table, z)
    return ground


def check_rows(rows: Sequence[float], *, field: str) -> np.ndarray:
    """A sounding as an (n, 3) array [height m, speed m/s, from deg], checked; raises ConfigError."""
    t = np.asarray(rows, dtype=float).reshape(-1, 3)
    h, v, d = t[:, 0], t[:, 1], t[:, 2]
    with np.errstate(invalid="ignore"):  # every row at once: a Monte Carlo re-checks each drop's table
        below = h < 0.0
        unsorted = np.zeros(h.size, dtype=bool)
        unsorted[1:] = h[1:] <= h[:-1]
        too_fast = ~((v >= 0.0) & (v <= MAX_WIND_SPEED))
        off_compass = ~((d >= 0.0) & (d < 360.0))
    bad = below | unsorted | too_fast | off_compass
    if not bad.any():
        return t
    i = int(np.argmax(bad))  # the first bad row, by the first of its faults
    where = f"{field}[{i}]"
    if below[i]:
        raise ConfigError(where, f"height {h[i]:g} m is below the drop zone; heights are >= 0 m")
    if unsorted[i]:
        raise ConfigError(where, f"height {h[i]:g} m is not above the previous row's {h[i - 1]:g} m "
                          "(rows must be sorted by increasing height)")
    if too_fast[i]:
        raise ConfigError(where, f"speed {v[i]:g} m/s is outside [0, {MAX_WIND_SPEED:g}] m/s")
    raise ConfigError(where, f"direction {d[i]:g} deg is outside [0, 360) deg true")


def read_csv(path: str | Path, *, field: str = "wind.table_file") -> np.ndarray:
    """A CSV sounding: rows of height_m, speed_m_s, from_deg (a header line is allowed)."""
    p = Path(path)
    try:
        if not p.is_file():
            raise ConfigError(field, f"{path} is not a regular file")
        if p.stat().st_size > MAX_TABLE_BYTES:
            raise ConfigError(field, f"{path} is larger than {MAX_TABLE_BYTES} bytes: not a sounding")
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(field, f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(field, f"{path} is not UTF-8 text") from None
    rows: list[float] = []
    for n, line in enumerate(csv.reader(text.splitlines()), start=1):
        if not line or line[0].strip().startswith("#"):
            continue
        try:
            values = [float(x) for x in line]
        except ValueError:
            if not rows and n == 1:
                continue  # a header
            # never quote the line: the file may not be a sounding at all (a secret, for a caller)
            raise ConfigError(field, f"{path} line {n}: expected three numbers height_m, speed_m_s, from_deg") from None
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise ConfigError(field, f"{path} line {n}: expected height_m, speed_m_s, from_deg")
        rows += values
    if not rows:
        raise ConfigError(field, f"{path} holds no rows of height_m, speed_m_s, from_deg")
    return check_rows(rows, field=field)


def wind_table(values: Mapping[str, Any], *, top: float) -> WindTable | None:
    """The kernel's (heights, east, north) table for validated parameter values; None for calm air.

    top: the highest height the stick reaches, m (the laws are tabulated up to it). With
    wind.turbulence, one Dryden gust realisation seeded by wind.seed is added.
    """
    mean = mean_table(values, top=top)
    level = values.get("wind.turbulence", "none")
    if level == "none":
        return mean
    z = grid([mean], top=top, turbulence=True)
    return with_gusts(resample(mean, z), level=level, rng=np.random.default_rng(values["wind.seed"]))


def resample(table: WindTable | None, z: np.ndarray) -> WindTable:
    """The same piecewise-linear wind on heights z (a superset of the table's heights keeps it exact)."""
    w = at(table, z)
    return z.copy(), w[0], w[1]


def grid(tables: Sequence[WindTable | None], *, top: float, turbulence: bool) -> np.ndarray:
    """Heights (m) on which several tables (and gusts) are tabulated together: the union of theirs."""
    parts = [t[0] for t in tables if t is not None] + ([gust_heights(top)] if turbulence else [])
    return np.unique(np.concatenate(parts)) if parts else np.array([0.0])


def stack(tables: Sequence[WindTable | None], z: np.ndarray) -> WindSet | None:
    """Several tables (None: calm) on heights z (a superset of theirs), one row each; None if all are calm."""
    if all(t is None for t in tables):
        return None
    rows = [resample(t, z) for t in tables]
    return z, np.array([r[1] for r in rows]), np.array([r[2] for r in rows])


def with_gusts(table: WindTable, *, level: str, rng: np.random.Generator) -> WindTable:
    """A table with one frozen Dryden gust realisation added on its own heights."""
    ge, gn = gust_profile(table[0], level=level, rng=rng)
    return table[0], table[1] + ge, table[2] + gn


def mean_table(values: Mapping[str, Any], *, top: float) -> WindTable | None:
    """The mean wind of validated parameter values as the kernel's table; None for calm air."""
    profile = values["wind.profile"]
    if profile == "table":
        rows = values["wind.table"]
        t = check_rows(rows, field="wind.table") if rows else (
            read_csv(values["wind.table_file"]) if values["wind.table_file"] else None)
        if t is None:
            raise ConfigError("wind.table", "wind.profile is table: give wind.table rows or wind.table_file")
        e, n = components(t[:, 1], t[:, 2])
        return t[:, 0].copy(), e, n
    speed, direction = values["wind.speed"], values["wind.direction"]
    if speed == 0.0:
        return None
    if profile == "constant":
        e, n = components(speed, direction)
        return np.array([0.0]), np.array([float(e)]), np.array([float(n)])
    z = np.unique(np.concatenate([_NEAR_GROUND, np.arange(200.0, top + 50.0, 25.0)]))
    zr = values["wind.reference_height"]
    if profile == "power":
        u = speed * (z / zr) ** values["wind.exponent"]
    else:  # log law
        z0 = values["wind.roughness"]
        if not zr >= z0 * LOG_LAW_MIN_RATIO:
            raise ConfigError("wind.reference_height", f"must be at least {LOG_LAW_MIN_RATIO:g} x wind.roughness "
                              f"({z0:g} m) for the log law (ln(z_ref/z0) divides the speed)")
        u = speed * np.log(np.maximum(z, max(z0, WIND_FLOOR)) / z0) / math.log(zr / z0)
    worst = int(np.argmax(u))
    if not np.all(np.isfinite(u)) or u[worst] > MAX_WIND_SPEED:  # a wind no drop is flown in
        raise ConfigError("wind.profile", f"the {profile} law gives {u[worst]:.4g} m/s at {z[worst]:g} m, above the "
                          f"{MAX_WIND_SPEED:g} m/s any wind may have below the stick's {top:g} m (wind.speed, "
                          "wind.reference_height, wind.exponent or wind.roughness)")
    e, n = components(u, direction)
    return z, e, n
