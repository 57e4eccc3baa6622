"""KML 2.2 and KMZ through fastkml (and pygeoif geometries); XML with a DTD or entities is refused (defusedxml)."""

from __future__ import annotations

import io
import json
import re
import zipfile
from collections.abc import Iterator, Sequence
from typing import Any
from xml.etree.ElementTree import ParseError

from defusedxml import DefusedXmlException
from defusedxml.ElementTree import fromstring as safe_fromstring
from fastkml import KML, Data, Document, ExtendedData, Folder, KmlDateTime, Placemark, SchemaData, TimeSpan
from pygeoif.factories import shape

from services.backend.overlays.features import Feature, OverlayError, Parsed
from services.backend.security.depth import TooDeep, check_xml_depth

KML_NS = "http://www.opengis.net/kml/2.2"
_OLD_NS = re.compile(rb"http://earth\.google\.com/kml/2\.[012]")
MAX_KMZ_BYTES = 64 * 1024 * 1024
"""Most bytes a KMZ's KML may unpack to (a zip bomb stops here)."""


def _plain(value: Any) -> Any:
    """pygeoif's ``__geo_interface__`` as JSON types (lists, no bbox)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if k != "bbox"}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _placemarks(container: Any) -> Iterator[Placemark]:
    for item in getattr(container, "features", None) or []:
        if isinstance(item, Placemark):
            yield item
        else:
            yield from _placemarks(item)


def _extended(pm: Placemark) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for element in pm.extended_data.elements if pm.extended_data else []:
        if isinstance(element, Data) and element.name:
            out[element.name] = element.value
        elif isinstance(element, SchemaData):
            for simple in element.data:
                if simple.name:
                    out[simple.name] = simple.value
    return out


def read_kml(data: bytes) -> Parsed:
    """The placemarks of a KML document as features (placemarks without a readable geometry are skipped)."""
    try:
        root = safe_fromstring(data, forbid_dtd=True)
    except DefusedXmlException as exc:
        raise OverlayError(f"the KML declares a DTD or entities, which are refused ({type(exc).__name__})") from exc
    except ParseError as exc:
        raise OverlayError(f"not well-formed XML: {exc}") from exc
    try:
        check_xml_depth(root)
    except TooDeep as exc:
        raise OverlayError(f"KML refused: {exc}") from exc
    data = _OLD_NS.sub(KML_NS.encode(), data)
    if root.tag.rsplit("}", 1)[-1] != "kml":
        raise OverlayError(f"not a KML document: its root element is {root.tag.rsplit('}', 1)[-1]!r}, not 'kml'")
    try:
        doc = KML.from_string(data, strict=False)  # type: ignore[arg-type]  # lxml parses bytes (and their encoding)
    except (ValueError, TypeError, AttributeError) as exc:
        raise OverlayError(f"unreadable KML: {exc}") from exc
    features: list[Feature] = []
    skipped: list[dict[str, Any]] = []
    for i, pm in enumerate(_placemarks(doc)):
        name = (pm.name or "").strip() or f"placemark {i + 1}"
        if pm.geometry is None:
            skipped.append({"feature": i, "name": name, "error": "no readable geometry"})
            continue
        props = _extended(pm)
        if pm.description:
            props.setdefault("description", pm.description)
        begin = end = None
        if isinstance(pm.times, TimeSpan):
            begin = pm.times.begin.dt if pm.times.begin else None
            end = pm.times.end.dt if pm.times.end else None
        geometry = _plain(pm.geometry.__geo_interface__)
        features.append(Feature(name, geometry, props, props.get("id") or pm.id or None, begin, end))  # type: ignore[arg-type]
    return Parsed(features, skipped)


def read_kmz(data: bytes) -> Parsed:
    """The KML inside a KMZ (``doc.kml``, else its first ``.kml``)."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile as exc:
        raise OverlayError("not a KMZ file: it is not a zip archive") from exc
    with archive:
        names = [i for i in archive.infolist() if i.filename.lower().endswith(".kml") and not i.is_dir()]
        if not names:
            raise OverlayError("the KMZ holds no .kml document")
        entry = next((i for i in names if i.filename.lower() == "doc.kml"), names[0])
        if entry.file_size > MAX_KMZ_BYTES:
            raise OverlayError(
                f"the KMZ's {entry.filename} unpacks to {entry.file_size} bytes; at most {MAX_KMZ_BYTES}"
            )
        with archive.open(entry) as f:
            inner = f.read(MAX_KMZ_BYTES + 1)
        if len(inner) > MAX_KMZ_BYTES:
            raise OverlayError(f"the KMZ's {entry.filename} unpacks to more than {MAX_KMZ_BYTES} bytes")
    return read_kml(inner)


def _text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, separators=(",", ":"))


def _placemark(kind: str, f: Feature) -> Placemark:
    props = {k: v for k, v in f.properties.items() if v is not None}
    if f.ident is not None:
        props = {"id": f.ident, **props}
    data = ExtendedData(elements=[Data(name=k, value=_text(v)) for k, v in props.items()])
    times = None
    if f.begin is not None or f.end is not None:
        times = TimeSpan(
            begin=KmlDateTime(f.begin) if f.begin is not None else None,
            end=KmlDateTime(f.end) if f.end is not None else None,
        )
    geometry = shape(f.geometry)  # type: ignore[arg-type]  # a GeoJSON dict is a geo interface
    ident = f"{kind}-{re.sub(r'[^A-Za-z0-9_.-]', '_', f.ident)}" if f.ident else None
    return Placemark(id=ident, name=f.name, geometry=geometry, extended_data=data, times=times)


def write_kml(title: str, folders: Sequence[tuple[str, str, Sequence[Feature]]]) -> bytes:
    """A KML document named ``title`` with one folder per (kind, folder name, features)."""
    parts = [Folder(name=name, features=[_placemark(kind, f) for f in items]) for kind, name, items in folders]
    doc = KML(features=[Document(name=title, features=parts)])
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + doc.to_string(prettyprint=True).encode("utf-8")
