"""The release point on a map: `carp`'s result as GeoJSON (RFC 7946) and KML, about the drop zone's geodetic origin.

Features, each with a ``kind`` property: the drop-zone ``target`` (the map frame's origin),
the ``drop_zone`` rectangle (when its length and width are given), per aircraft its
``release`` point (its first exit), its ``track`` over its exits and its ``green_light``
window (where the first exit may come and the stick still land inside the drop zone), the
``footprint`` rectangle of the landings (along and across the ground track) and every
``landing`` point. Coordinates are longitude, latitude (degrees, WGS-84; physics/geodesy.py).
"""

from __future__ import annotations

import json
from typing import Any
from xml.sax.saxutils import escape

import numpy as np

from para_sim_ros.cluster.carp import Carp, aircraft_axes
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.geodesy import enu_to_lonlat
from para_sim_ros.physics.parameters import Scenario


def _rectangle(center: np.ndarray, along: np.ndarray, length: float, width: float) -> np.ndarray:
    """(5, 2) east/north corners of a length × width rectangle about center, its length along `along`, closed."""
    across = np.array([-along[1], along[0]])
    half = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5)]
    return np.array([center + a * length * along + b * width * across for a, b in half])


def carp_features(carp: Carp, scenario: Scenario, *, dz_length: float | None = None,
                  dz_width: float | None = None) -> dict[str, Any]:
    """The GeoJSON FeatureCollection of a CARP; ConfigError if the scenario has no geodetic origin."""
    origin = scenario.values.get("drop_zone.origin") or []
    if len(origin) != 2:
        raise ConfigError("drop_zone.origin", "a map needs the drop-zone target's [latitude, longitude] (WGS-84): "
                                              "--set drop_zone.origin='[lat, lon]'")
    height = float(scenario.elevation)
    ground, _, _ = aircraft_axes(scenario)  # the ground velocity at exit height (where it is does not matter)
    g = ground[:2]
    along = g / max(float(np.linalg.norm(g)), 1e-12)
    features: list[dict[str, Any]] = []

    def add(kind: str, kind_of: str, en: np.ndarray, **props: Any) -> None:
        lon, lat = enu_to_lonlat(en[:, 0], en[:, 1], origin=origin, height=height)
        coords: Any = [[float(x), float(y)] for x, y in zip(lon, lat, strict=True)]
        if kind_of == "Point":
            coords = coords[0]
        elif kind_of == "Polygon":
            coords = [coords]
        features.append({"type": "Feature", "geometry": {"type": kind_of, "coordinates": coords},
                         "properties": {"kind": kind, **props}})

    add("target", "Point", np.zeros((1, 2)), name="drop-zone target")
    if dz_length is not None and dz_width is not None:
        add("drop_zone", "Polygon", _rectangle(np.zeros(2), along, dz_length, dz_width), name="drop zone",
            length_m=dz_length, width_m=dz_width)
    planes: list[dict[str, Any]] = [dict(a) for a in carp.aircraft] or [
        {"id": "", "release": list(carp.release), "green_light": 0.0,
         "green_light_window": list(carp.green_light) if carp.green_light else None,
         "footprint": {"center": list(carp.center), "length": carp.length, "width": carp.width}}]
    stick = build_stick(scenario)
    for a in planes:
        name = a["id"] or "aircraft"
        release = np.array(a["release"], dtype=float)
        own = [s.exit_time for s in stick if s.aircraft == a["id"]]
        span = (max(own) - min(own)) if own else 0.0
        add("release", "Point", release[None], aircraft=name, name=f"{name} release point (first exit)",
            green_light_s=a["green_light"])
        add("track", "LineString", np.array([release, release + g * span]), aircraft=name,
            name=f"{name} track over its exits ({span:.1f} s)")
        window = a.get("green_light_window")
        if window is not None:
            lo, hi = (float(x) - float(a["green_light"]) for x in window)
            add("green_light", "LineString", np.array([release + g * lo, release + g * hi]), aircraft=name,
                name=f"{name} green-light window", window_s=[float(x) for x in window])
        f = a["footprint"]
        add("footprint", "Polygon", _rectangle(np.array(f["center"], dtype=float), along, float(f["length"]),
                                               float(f["width"])), aircraft=name, name=f"{name} landing footprint",
            length_m=float(f["length"]), width_m=float(f["width"]))
    for jid, e, n in carp.landings:
        add("landing", "Point", np.array([[e, n]]), id=jid, name=f"{jid} landing")
    return {"type": "FeatureCollection", "features": features}


def geojson_text(collection: dict[str, Any]) -> str:
    """The collection as a GeoJSON file's text."""
    return json.dumps(collection, indent=1) + "\n"


def kml_text(collection: dict[str, Any], *, title: str) -> str:
    """The same features as a KML 2.2 document (Google Earth, the planners' map tools)."""
    marks = []
    for f in collection["features"]:
        geom, props = f["geometry"], f["properties"]

        def ring(points: list[list[float]]) -> str:
            return " ".join(f"{x:.8f},{y:.8f},0" for x, y in points)

        if geom["type"] == "Point":
            body = f"<Point><coordinates>{ring([geom['coordinates']])}</coordinates></Point>"
        elif geom["type"] == "LineString":
            body = f"<LineString><coordinates>{ring(geom['coordinates'])}</coordinates></LineString>"
        else:
            body = (f"<Polygon><outerBoundaryIs><LinearRing><coordinates>{ring(geom['coordinates'][0])}"
                    "</coordinates></LinearRing></outerBoundaryIs></Polygon>")
        marks.append(f"  <Placemark><name>{escape(str(props.get('name', props['kind'])))}</name>"
                     f"<description>{escape(props['kind'])}</description>{body}</Placemark>")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<kml xmlns="http://www.opengis.net/kml/2.2"><Document>\n'
            f"  <name>{escape(title)}</name>\n" + "\n".join(marks) + "\n</Document></kml>\n")
