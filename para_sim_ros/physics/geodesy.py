"""The drop on a map: the map frame's east/north/up metres about the drop-zone target as WGS-84 latitude and longitude.

Everything inside stays in local ENU metres (the map frame, origin at the target); only an
export (GeoJSON, KML) converts, about the target's geodetic origin (`drop_zone.origin`,
`drop_zone.elevation` as its height) by pymap3d's ENU → geodetic transform on the WGS-84
ellipsoid (exact, not a flat-earth approximation: the error of one over a 2 km footprint is
centimetres, over a 20 km formation track metres).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymap3d


def enu_to_lonlat(east: Sequence[float] | np.ndarray, north: Sequence[float] | np.ndarray, *,
                  origin: Sequence[float], height: float) -> tuple[np.ndarray, np.ndarray]:
    """(longitude, latitude), degrees, of points `east`, `north` m from the target.

    origin: the target's [latitude, longitude], degrees; height: its ellipsoidal height, m. The
    points are taken on the drop zone's level (up = 0).
    """
    e, n = np.asarray(east, dtype=float), np.asarray(north, dtype=float)
    lat, lon, _ = pymap3d.enu2geodetic(e, n, np.zeros_like(e), float(origin[0]), float(origin[1]), float(height))
    return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)
