"""The features overlays are made of, and the checks every geometry passes before it is kept."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from services.backend.lifecycle.geometry import valid_ring

MAX_FEATURES = 5000
MAX_POSITIONS = 200_000
GEOMETRY_TYPES = frozenset(
    {"Point", "MultiPoint", "LineString", "MultiLineString", "Polygon", "MultiPolygon", "GeometryCollection"}
)


class OverlayError(ValueError):
    """A file that cannot become an overlay, with every problem found (``feature``: where, ``error``: what)."""

    def __init__(self, message: str, problems: Sequence[dict[str, Any]] = ()) -> None:
        super().__init__(message)
        self.message = message
        self.problems = list(problems)


@dataclass(frozen=True, slots=True)
class Feature:
    """One feature: a GeoJSON geometry (RFC 7946: [lon, lat(, alt)]), its name, id and flat properties."""

    name: str
    geometry: dict[str, Any]
    properties: dict[str, Any] = field(default_factory=dict)
    ident: str | None = None
    begin: datetime | None = None
    end: datetime | None = None


@dataclass(frozen=True, slots=True)
class Parsed:
    """What a file held: its features, and the entries left out (no geometry) with why."""

    features: list[Feature]
    skipped: list[dict[str, Any]] = field(default_factory=list)


def _position(p: Any) -> str | None:
    if not isinstance(p, (list, tuple)) or not 2 <= len(p) <= 3:
        return "a position is [longitude, latitude] or [longitude, latitude, altitude]"
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in p):
        return "positions must be finite numbers"
    if not (-180 <= p[0] <= 180 and -90 <= p[1] <= 90):
        return "positions must be WGS84 longitude/latitude in degrees (longitude first)"
    return None


def _positions(coords: Any, depth: int) -> tuple[int, str | None]:
    """Count positions nested ``depth`` lists deep and find the first problem."""
    if depth == 0:
        return 1, _position(coords)
    if not isinstance(coords, (list, tuple)):
        return 0, "coordinates are nested lists of positions"
    total = 0
    for item in coords:
        n, problem = _positions(item, depth - 1)
        total += n
        if problem:
            return total, problem
    return total, None


_DEPTH = {"Point": 0, "MultiPoint": 1, "LineString": 1, "MultiLineString": 2, "Polygon": 2, "MultiPolygon": 3}
_MIN = {"LineString": 2, "MultiPoint": 1}


def check_geometry(geometry: Any) -> tuple[int, str | None]:
    """Positions in a GeoJSON geometry and why it is not usable (None when it is)."""
    if not isinstance(geometry, dict) or geometry.get("type") not in GEOMETRY_TYPES:
        return 0, f"a geometry is an object whose type is one of {', '.join(sorted(GEOMETRY_TYPES))}"
    kind = geometry["type"]
    if kind == "GeometryCollection":
        parts = geometry.get("geometries")
        if not isinstance(parts, list) or not parts:
            return 0, "a GeometryCollection needs a non-empty geometries list"
        total = 0
        for part in parts:
            n, problem = check_geometry(part)
            total += n
            if problem:
                return total, problem
        return total, None
    coords = geometry.get("coordinates")
    total, problem = _positions(coords, _DEPTH[kind])
    if problem:
        return total, problem
    if kind in _MIN and len(coords or ()) < _MIN[kind]:
        return total, f"a {kind} needs at least {_MIN[kind]} positions"
    rings: list[Any] = [coords] if kind == "Polygon" else list(coords or ()) if kind == "MultiPolygon" else []
    for polygon in rings:
        if not polygon:
            return total, "a polygon needs an outer ring"
        for ring in polygon:
            ring_problem = valid_ring(ring)
            if ring_problem:
                return total, ring_problem
    return total, None


def validated(features: Sequence[Feature]) -> list[Feature]:
    """``features`` when every geometry is usable and within limits; OverlayError listing the problems else."""
    if not features:
        raise OverlayError("the file holds no features with a geometry")
    if len(features) > MAX_FEATURES:
        raise OverlayError(f"the file holds {len(features)} features; at most {MAX_FEATURES} are accepted")
    problems: list[dict[str, Any]] = []
    positions = 0
    for i, f in enumerate(features):
        n, problem = check_geometry(f.geometry)
        positions += n
        if problem:
            problems.append({"feature": i, "name": f.name, "error": problem})
    if positions > MAX_POSITIONS:
        raise OverlayError(f"the file holds {positions} positions; at most {MAX_POSITIONS} are accepted")
    if problems:
        raise OverlayError(f"{len(problems)} of {len(features)} features have unusable geometry", problems[:50])
    return list(features)


def polygons(geometry: dict[str, Any]) -> list[list[list[list[float]]]]:
    """The polygons (rings of [lon, lat]) of a geometry: itself, its parts, or none."""
    kind = geometry["type"]
    if kind == "Polygon":
        return [_flat_polygon(geometry["coordinates"])]
    if kind == "MultiPolygon":
        return [_flat_polygon(p) for p in geometry["coordinates"]]
    if kind == "GeometryCollection":
        return [p for g in geometry["geometries"] for p in polygons(g)]
    return []


def _flat_polygon(rings: Any) -> list[list[list[float]]]:
    return [[[float(p[0]), float(p[1])] for p in ring] for ring in rings]
