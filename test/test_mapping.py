"""The drop on a map: ENU → WGS-84 (physics/geodesy.py) and carp's GeoJSON and KML (mapping.py)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import geojson
import numpy as np
import pytest
from conftest import run_cli

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.geodesy import enu_to_lonlat
from para_sim_ros.physics.parameters import Scenario

#: WGS-84: semi-major axis, m, and first eccentricity squared (NIMA TR8350.2).
A, E2 = 6378137.0, 6.69437999014e-3
ORIGIN = [35.1189, -79.0042]  # a drop zone's target, degrees
SET = ["--set", f"drop_zone.origin={ORIGIN}", "--set", "drop_zone.elevation=120", "--set", "wind.speed=6",
       "--set", "wind.direction=300"]


def _ecef(lat: float, lon: float, h: float) -> np.ndarray:
    """Geodetic → ECEF, written out here independently of the product's library."""
    la, lo = np.radians(lat), np.radians(lon)
    n = A / np.sqrt(1.0 - E2 * np.sin(la) ** 2)
    return np.array([(n + h) * np.cos(la) * np.cos(lo), (n + h) * np.cos(la) * np.sin(lo), (n * (1 - E2) + h) * np.sin(la)])


def _enu(lat: float, lon: float, *, origin: list[float], h0: float) -> np.ndarray:
    """A point's east, north, up about the origin (the ECEF difference rotated into the origin's local frame)."""
    la, lo = np.radians(origin[0]), np.radians(origin[1])
    d = _ecef(lat, lon, h0) - _ecef(origin[0], origin[1], h0)
    rot = np.array([[-np.sin(lo), np.cos(lo), 0.0],
                    [-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)],
                    [np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]])
    return rot @ d


def test_a_kilometre_north_of_the_equator_is_the_meridian_arc():
    # At latitude 0 the meridian's radius of curvature is a(1 - e²): 1,000 m is 1000 / 6,335,439 rad.
    lon, lat = enu_to_lonlat([0.0], [1000.0], origin=[0.0, 0.0], height=0.0)
    assert lat[0] == pytest.approx(np.degrees(1000.0 / (A * (1.0 - E2))), abs=1e-8) and abs(lon[0]) < 1e-12
    lon, lat = enu_to_lonlat([1000.0], [0.0], origin=[0.0, 0.0], height=0.0)  # east: the equator's radius a
    assert lon[0] == pytest.approx(np.degrees(1000.0 / A), abs=1e-8)


def test_a_bad_origin_is_refused_naming_it():
    for bad, needle in (([95.0, 0.0], r"origin\[0\]: latitude 95"), ([10.0], "got 1 numbers"),
                        ([10.0, 200.0], r"origin\[1\]")):
        with pytest.raises(ConfigError, match=needle):
            Scenario.from_values({"drop_zone.origin": bad})


def test_carp_writes_a_valid_geojson_whose_release_point_is_the_enu_one(tmp_path):
    out, kml = tmp_path / "carp.geojson", tmp_path / "carp.kml"
    r = run_cli("carp", *SET, "--dz-length", "1500", "--dz-width", "800", "--geojson", str(out), "--kml", str(kml))
    assert r.returncode == 0, r.stderr
    assert geojson.loads(out.read_text()).is_valid, geojson.loads(out.read_text()).errors()
    doc = json.loads(out.read_text())  # geojson's reader rounds coordinates to 1e-6 degrees (11 cm): read as written
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert {"target", "drop_zone", "release", "track", "footprint", "landing"} <= set(kinds)
    enu = json.loads(run_cli("carp", *SET, "--dz-length", "1500", "--dz-width", "800", "--json").stdout)
    release = next(f for f in doc["features"] if f["properties"]["kind"] == "release")
    lon, lat = release["geometry"]["coordinates"]
    east, north, up = _enu(lat, lon, origin=ORIGIN, h0=120.0)
    assert np.hypot(east - enu["release"][0], north - enu["release"][1]) < 0.01  # the issue asks 1 m; it is mm
    assert abs(up) < 1.0  # on the drop zone's level, the Earth's curve over a few hundred metres
    target = next(f for f in doc["features"] if f["properties"]["kind"] == "target")
    assert target["geometry"]["coordinates"] == pytest.approx([ORIGIN[1], ORIGIN[0]], abs=1e-12)
    landings = [f for f in doc["features"] if f["properties"]["kind"] == "landing"]
    assert [f["properties"]["id"] for f in landings] == [p["id"] for p in enu["footprint"]["landings"]]
    placemarks = ET.parse(kml).getroot().findall(".//{http://www.opengis.net/kml/2.2}Placemark")
    assert len(placemarks) == len(doc["features"])


def test_a_map_without_an_origin_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "carp.geojson"
    r = run_cli("carp", "--geojson", str(out))
    assert r.returncode == 2 and "drop_zone.origin" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_a_formation_has_a_release_track_and_footprint_per_aircraft(tmp_path):
    out = tmp_path / "nine.geojson"
    r = run_cli("carp", "--config", "config/formation_nine_ship.yaml", *SET, "--dz-length", "3000", "--dz-width",
                "1500", "--geojson", str(out))
    assert r.returncode == 0, r.stderr
    doc = geojson.loads(out.read_text())
    assert doc.is_valid, doc.errors()
    per = {k: sum(1 for f in doc["features"] if f["properties"]["kind"] == k) for k in ("release", "track",
                                                                                       "footprint", "landing")}
    assert per == {"release": 9, "track": 9, "footprint": 9, "landing": 162}
