"""GeoJSON (RFC 7946) read into features and written from them."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from services.backend.overlays.features import GEOMETRY_TYPES, Feature, OverlayError, Parsed
from services.backend.security.depth import TooDeep, load_json

WGS84_NAMES = frozenset({"urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:EPSG::4326", "EPSG:4326"})
NAME_KEYS = ("name", "Name", "NAME", "title")


def _crs_problem(doc: dict[str, Any]) -> str | None:
    crs = doc.get("crs")
    if crs is None:
        return None
    name = crs.get("properties", {}).get("name") if isinstance(crs, dict) else None
    if name in WGS84_NAMES:
        return None
    return f"its crs {name!r} is not WGS84 longitude/latitude (RFC 7946 GeoJSON is WGS84 only)"


def read_geojson(data: bytes) -> Parsed:
    """The features of a FeatureCollection, a Feature or a bare geometry."""
    try:
        doc = load_json(data)
    except UnicodeDecodeError as exc:
        raise OverlayError("not GeoJSON: the file is not UTF-8 text") from exc
    except TooDeep as exc:
        raise OverlayError(f"GeoJSON refused: {exc}") from exc
    except ValueError as exc:
        raise OverlayError(f"not GeoJSON: invalid JSON ({exc})") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("type"), str):
        raise OverlayError("not GeoJSON: the document is not an object with a type")
    problem = _crs_problem(doc)
    if problem:
        raise OverlayError(problem)
    kind = doc["type"]
    if kind == "FeatureCollection":
        items = doc.get("features")
        if not isinstance(items, list):
            raise OverlayError("a FeatureCollection needs a features list")
    elif kind == "Feature":
        items = [doc]
    elif kind in GEOMETRY_TYPES:
        items = [{"type": "Feature", "geometry": doc, "properties": {}}]
    else:
        raise OverlayError(f"not GeoJSON: unknown type {kind!r}")
    features: list[Feature] = []
    skipped: list[dict[str, Any]] = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or item.get("type") != "Feature":
            skipped.append({"feature": i, "name": f"feature {i + 1}", "error": "not a Feature object"})
            continue
        raw = item.get("properties")
        props: dict[str, Any] = raw if isinstance(raw, dict) else {}
        name = next((str(props[k]) for k in NAME_KEYS if props.get(k)), f"feature {i + 1}")
        if item.get("geometry") is None:
            skipped.append({"feature": i, "name": name, "error": "no geometry"})
            continue
        ident = item.get("id")
        features.append(Feature(name, item["geometry"], dict(props), None if ident is None else str(ident)))
    return Parsed(features, skipped)


def feature_dict(kind: str, f: Feature) -> dict[str, Any]:
    """A feature as a GeoJSON Feature whose properties carry ``kind``, ``name`` and its time span."""
    props: dict[str, Any] = {"kind": kind, "name": f.name, **f.properties}
    if f.begin is not None:
        props["begin"] = f.begin.isoformat()
    if f.end is not None:
        props["end"] = f.end.isoformat()
    return {"type": "Feature", "id": f.ident, "geometry": f.geometry, "properties": props}


def write_geojson(groups: Sequence[tuple[str, Sequence[Feature]]]) -> bytes:
    """One FeatureCollection of every (kind, features) group."""
    body = {"type": "FeatureCollection", "features": [feature_dict(k, f) for k, items in groups for f in items]}
    return json.dumps(body, separators=(",", ":")).encode("utf-8")
