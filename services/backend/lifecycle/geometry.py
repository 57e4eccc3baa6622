"""Planar tests on lon/lat GeoJSON polygons (zones are small: the flat approximation holds)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

Ring = Sequence[Sequence[float]]


def in_ring(lon: float, lat: float, ring: Ring) -> bool:
    """Whether (lon, lat) is inside a closed ring of [lon, lat] positions (even-odd rule)."""
    inside = False
    n = len(ring)
    j = n - 1
    for i in range(n):
        xi, yi = ring[i][0], ring[i][1]
        xj, yj = ring[j][0], ring[j][1]
        if (yi > lat) != (yj > lat) and lon < (xj - xi) * (lat - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside


def in_polygon(lon: float, lat: float, rings: Sequence[Ring]) -> bool:
    """Inside the outer ring and outside every hole of a GeoJSON Polygon's coordinates."""
    if not rings or not in_ring(lon, lat, rings[0]):
        return False
    return not any(in_ring(lon, lat, hole) for hole in rings[1:])


def valid_ring(ring: Ring) -> str | None:
    """Why a ring cannot be a zone boundary, or None when it can."""
    if len(ring) < 4:
        return "a ring needs at least four positions (three corners, closed)"
    if any(len(p) < 2 for p in ring):
        return "every position needs a longitude and a latitude"
    if list(ring[0][:2]) != list(ring[-1][:2]):
        return "a ring must end where it starts"
    if any(not (-180 <= p[0] <= 180 and -90 <= p[1] <= 90) for p in ring):
        return "positions must be WGS84 longitude/latitude in degrees"
    area2 = sum(ring[i][0] * ring[i + 1][1] - ring[i + 1][0] * ring[i][1] for i in range(len(ring) - 1))
    if area2 == 0:
        return "a ring must enclose an area"
    return None


M_PER_DEG = 111_195.0
"""Metres per degree of latitude (spherical earth; zones are small)."""


def boundary_distance_m(lon: float, lat: float, rings: Sequence[Ring]) -> float:
    """Distance (m) from (lon, lat) to the nearest edge of the polygon: positive inside, negative outside."""
    kx = M_PER_DEG * math.cos(math.radians(lat))
    nearest = math.inf
    for ring in rings:
        for a, b in itertools.pairwise(ring):
            ax, ay = (a[0] - lon) * kx, (a[1] - lat) * M_PER_DEG
            bx, by = (b[0] - lon) * kx, (b[1] - lat) * M_PER_DEG
            nearest = min(nearest, _to_segment(ax, ay, bx, by))
    return nearest if in_polygon(lon, lat, rings) else -nearest


def _to_segment(ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from the origin to the segment a-b."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, -(ax * dx + ay * dy) / length2))
    return math.hypot(ax + t * dx, ay + t * dy)
