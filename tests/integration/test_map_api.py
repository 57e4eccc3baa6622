"""Base layers, overlay imports and exports through the real back end (dev broker, MongoDB-protocol server)."""

from __future__ import annotations

import gzip
import io
import json
import uuid
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import mapbox_vector_tile
import pytest

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.overlays.kml import read_kml
from services.backend.service import Backend
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.common import GeoPosition, ObjectClass
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import FixSource, LocalizedObject
from shared.contracts.topics import TopicKind
from tests.fixtures import tilesets
from tests.fixtures.mosquitto import DevBroker

ADMIN_PASSWORD = "map-admin-password-42"
PASSWORD = "long-enough-password-7"
KML = "application/vnd.google-earth.kml+xml"
KMZ = "application/vnd.google-earth.kmz"
GEOJSON = "application/geo+json"
T0 = datetime(2026, 4, 2, 9, 0, 0, tzinfo=UTC)
LAT0, LON0 = 38.1000, 23.7800
SQUARE = "23.7810,38.0990,0 23.7830,38.0990,0 23.7830,38.1010,0 23.7810,38.1010,0 23.7810,38.0990,0"


def kml_doc(body: str) -> bytes:
    return f'<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document>{body}</Document></kml>'.encode()


def polygon(name: str, coords: str, extended: str = "") -> str:
    data = f"<ExtendedData>{extended}</ExtendedData>" if extended else ""
    return (
        f"<Placemark><name>{name}</name>{data}<Polygon><outerBoundaryIs><LinearRing><coordinates>{coords}"
        "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>"
    )


@dataclass
class Env:
    backend: Backend
    client: Any
    tokens: dict[str, str]
    folder: Path
    publisher: Bus

    def call(self, method: str, url: str, role: str = "viewer", **kw: Any) -> Any:
        headers = {"Authorization": f"Bearer {self.tokens[role]}", **kw.pop("headers", {})}
        return self.client.open(url, method=method, headers=headers, **kw)

    def upload(self, query: str, data: bytes, media: str, role: str = "officer") -> Any:
        return self.call("POST", f"/api/v1/overlays/import?{query}", role, data=data, content_type=media)


@pytest.fixture(scope="module")
def env(mqtt_dev_broker: DevBroker, mongo_uri: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Env]:
    folder = tmp_path_factory.mktemp("basemaps")
    db_name = f"map_{uuid.uuid4().hex[:12]}"
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=db_name,
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        instance=f"map{uuid.uuid4().hex[:6]}",
        ingest_batch_wait_ms=2,
        stream_poll_s=0.05,
        token_cache_s=0,
        basemap_dirs=[folder],
    )
    # session_expiry_s=0: this one-off back end leaves no offline member in the share group behind it
    backend = Backend(settings, BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)).start()
    assert backend.bus.wait_connected(10), backend.bus.last_error
    client = backend.app.test_client()
    admin = client.post("/api/v1/auth/login", json={"username": "admin", "password": ADMIN_PASSWORD}).json["token"]
    tokens = {"admin": admin}
    for role in ("viewer", "officer"):
        made = client.post(
            "/api/v1/users",
            json={"username": f"{role}1", "role": role, "password": PASSWORD},
            headers={"Authorization": f"Bearer {admin}"},
        )
        assert made.status_code == 201, made.json
        tokens[role] = client.post("/api/v1/auth/login", json={"username": f"{role}1", "password": PASSWORD}).json[
            "token"
        ]
    publisher = Bus(BusSettings(url=mqtt_dev_broker.url), service="localization", instance="map", persistent=False)
    publisher.start()
    assert publisher.wait_connected(10)
    try:
        yield Env(backend, client, tokens, folder, publisher)
    finally:
        publisher.stop()
        backend.store.client.drop_database(db_name)
        backend.stop()


def test_base_layers_are_listed_and_served_from_the_folder(env: Env) -> None:
    raster = tilesets.raster_mbtiles(env.folder / "Streets.mbtiles")
    vector = tilesets.pmtiles(env.folder / "roads.pmtiles", vector=True)
    tilesets.geotiff(env.folder / "ortho.tif")
    (env.folder / "broken.mbtiles").write_bytes(b"garbage" * 50)
    env.backend.context.basemaps.scan(force=True)
    listed = env.call("GET", "/api/v1/basemaps")
    assert listed.status_code == 200, listed.json
    by_id = {b["id"]: b for b in listed.json["items"]}
    assert set(by_id) == {"streets", "roads", "ortho"}
    assert by_id["roads"]["kind"] == "vector" and by_id["roads"]["vector_layers"] == ["roads"]
    assert by_id["ortho"]["source"] == "geotiff" and by_id["streets"]["tiles"] == "/api/v1/basemaps/streets/{z}/{x}/{y}"
    assert [p["file"] for p in listed.json["problems"]] == ["broken.mbtiles"]

    z, x, y = raster[0]
    tile = env.call("GET", f"/api/v1/basemaps/streets/{z}/{x}/{y}")
    assert tile.status_code == 200 and tile.mimetype == "image/png" and tile.data.startswith(b"\x89PNG")
    assert tile.headers["Cache-Control"] == "private, max-age=3600"
    again = env.call("GET", f"/api/v1/basemaps/streets/{z}/{x}/{y}", headers={"If-None-Match": tile.headers["ETag"]})
    assert again.status_code == 304
    z, x, y = vector[0]
    mvt = env.call("GET", f"/api/v1/basemaps/roads/{z}/{x}/{y}")
    assert mvt.status_code == 200 and mvt.headers["Content-Encoding"] == "gzip"
    assert "roads" in mapbox_vector_tile.decode(gzip.decompress(mvt.data))
    assert env.call("GET", "/api/v1/basemaps/streets/3/0/0").status_code == 204
    assert env.call("GET", "/api/v1/basemaps/streets/3/8/0").status_code == 400
    assert env.call("GET", "/api/v1/basemaps/nope/3/0/0").status_code == 404
    assert env.client.get(f"/api/v1/basemaps/streets/{z}/{x}/{y}").status_code == 401
    paths = env.client.get("/api/v1/openapi.json").json["paths"]
    assert "/api/v1/basemaps/{layer_id}/{z}/{x}/{y}" in paths and "/api/v1/overlays/import" in paths
    body = paths["/api/v1/overlays/import"]["post"]["requestBody"]["content"]
    assert KML in body and KMZ in body and GEOJSON in body


def test_kml_polygons_become_zones_with_their_rules(env: Env) -> None:
    doc = kml_doc(
        "<Folder><name>areas</name>"
        + polygon(
            "Depot",
            SQUARE,
            '<Data name="severity"><value>critical</value></Data>'
            '<Data name="classes"><value>person,vehicle</value></Data>',
        )
        + "</Folder>"
        + polygon("Gate", SQUARE.replace("23.78", "23.79"))
        + "<Placemark><name>Mast</name><Point><coordinates>23.78,38.10</coordinates></Point></Placemark>"
    )
    assert env.upload("target=zones", doc, KML, role="viewer").status_code == 403
    made = env.upload("target=zones&severity=info", doc, KML)
    assert made.status_code == 201, made.json
    zones = {z["name"]: z for z in made.json["zones"]}
    assert zones["Depot"]["severity"] == "critical" and zones["Depot"]["classes"] == ["person", "vehicle"]
    assert zones["Gate"]["severity"] == "info" and zones["Gate"]["created_by"] == "officer1"
    assert made.json["skipped"] == [{"feature": 2, "name": "Mast", "error": "a Point is not an area"}]
    stored = {z["id"] for z in env.call("GET", "/api/v1/zones").json["items"]}
    assert {z["id"] for z in made.json["zones"]} <= stored
    history = env.call("GET", f"/api/v1/zones/{zones['Depot']['id']}/history").json["items"]
    assert [h["action"] for h in history] == ["created"]


def test_kmz_and_geojson_layers_are_kept_listed_and_deleted(env: Env) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        z.writestr("doc.kml", kml_doc(polygon("Field", SQUARE)))
        z.writestr("files/icon.png", tilesets.png((0, 0, 0), 4))
    made = env.upload("target=layer&name=Fields", buffer.getvalue(), KMZ)
    assert made.status_code == 201, made.json
    layer = made.json["layer"]
    assert layer["name"] == "Fields" and layer["source_format"] == "kmz" and layer["feature_count"] == 1
    assert layer["bounds"] == pytest.approx([23.781, 38.099, 23.783, 38.101])
    geo = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "id": "r1",
                "properties": {"name": "Route 1"},
                "geometry": {"type": "LineString", "coordinates": [[23.78, 38.10], [23.79, 38.11]]},
            },
            {"type": "Feature", "properties": {}, "geometry": None},
        ],
    }
    routes = env.upload("target=layer&name=Routes", json.dumps(geo).encode(), GEOJSON)
    assert routes.status_code == 201, routes.json
    assert routes.json["skipped"] == [{"feature": 1, "name": "feature 2", "error": "no geometry"}]
    ident = routes.json["layer"]["id"]
    names = [item["name"] for item in env.call("GET", "/api/v1/overlays").json["items"]]
    assert "Fields" in names and "Routes" in names
    features = env.call("GET", f"/api/v1/overlays/{ident}")
    assert features.mimetype == GEOJSON
    assert features.json["features"][0]["properties"]["name"] == "Route 1"
    assert features.json["features"][0]["geometry"]["coordinates"] == [[23.78, 38.10], [23.79, 38.11]]
    assert env.call("DELETE", f"/api/v1/overlays/{ident}", "viewer").status_code == 403
    assert env.call("DELETE", f"/api/v1/overlays/{ident}", "officer").status_code == 204
    assert env.call("GET", f"/api/v1/overlays/{ident}").status_code == 404


BOMB = (
    b'<?xml version="1.0"?><!DOCTYPE kml [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>'
    b'<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>&b;</name></Document></kml>'
)


@pytest.mark.parametrize(
    ("data", "media", "message"),
    [
        (b"<kml><Document><Placemark>", KML, "not well-formed XML"),
        (BOMB, KML, "DTD or entities"),
        (b'<?xml version="1.0"?><gpx></gpx>', KML, "root element is 'gpx'"),
        (kml_doc("<name>nothing</name>"), KML, "no features with a geometry"),
        (b"PK\x03\x04 not really a zip", KMZ, "not a zip archive"),
        (b'{"type": "Point", "coordinates": [38.1, 123.78]}', GEOJSON, "longitude first"),
        (
            b'{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1]]]}}',
            GEOJSON,
            "at least four positions",
        ),
        (
            b'{"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "EPSG:2100"}}}',
            GEOJSON,
            "not WGS84",
        ),
        (b"\xff\xfe garbage", GEOJSON, "not UTF-8"),
        (b"", KML, "empty"),
    ],
)
def test_bad_files_are_refused_with_a_clear_reason(env: Env, data: bytes, media: str, message: str) -> None:
    before = len(env.call("GET", "/api/v1/zones").json["items"])
    refused = env.upload("target=zones", data, media)
    assert refused.status_code == 400, refused.json
    assert refused.json["error"]["code"] == "invalid_overlay"
    assert message in refused.json["error"]["message"] + json.dumps(refused.json["error"].get("details"))
    assert len(env.call("GET", "/api/v1/zones").json["items"]) == before


def test_upload_media_and_size_limits(env: Env) -> None:
    assert env.upload("target=zones", b"<kml/>", "text/plain").status_code == 415
    assert env.upload("target=nothing", kml_doc(polygon("x", SQUARE)), KML).status_code == 400
    big = kml_doc("<name>" + "x" * (17 * 1024 * 1024) + "</name>")
    assert env.upload("target=layer", big, KML).status_code == 413


def fix(i: int, object_id: str, label: ObjectClass) -> LocalizedObject:
    base = EXAMPLES[TopicKind.LOCALIZED].model_dump()
    fields = {
        "id": uuid.uuid4().hex,
        "timestamp": datetime.now(UTC),
        "source": FixSource.TRACK,
        "object_id": object_id,
        "asset": "uav1",
        "camera": "exp",
        "frame_seq": i,
        "capture_time": T0 + timedelta(seconds=i),
        "label": label,
        "score": 0.8,
        "speed_mps": None,
        "heading_deg": None,
        "position": GeoPosition(lat=LAT0 + 1e-5 * i, lon=LON0 + 2e-5 * i, alt_m=250.0),
    }
    return LocalizedObject.model_validate({**base, **fields})


def test_exported_kml_reads_back_with_the_same_objects_and_zones(env: Env) -> None:
    ids = [f"x-{uuid.uuid4().hex[:6]}" for _ in range(3)]
    infos = [
        env.publisher.publish(topics.localized("uav1", "exp"), fix(i, oid, ObjectClass.VEHICLE))
        for oid in ids
        for i in range(5)
    ]
    for info in infos:
        info.wait_for_publish(5)

    def objects() -> list[dict[str, Any]]:
        items: list[dict[str, Any]] = env.call("GET", "/api/v1/objects?camera=exp").json["items"]
        return [o for o in items if o["fixes"] == 5]

    zone = env.upload("target=zones&name=export", kml_doc(polygon("Yard", SQUARE)), KML)
    assert zone.status_code == 201, zone.json
    stored = wait_until(lambda: len(objects()) == 3 and objects(), timeout=60)
    assert stored, "the three objects were stored"
    window = "start=2026-04-02T08:00:00Z&end=2026-04-02T10:00:00Z"
    kml = env.call("GET", f"/api/v1/overlays/export?format=kml&{window}")
    assert kml.status_code == 200 and kml.mimetype == KML
    assert kml.headers["Content-Disposition"].startswith('attachment; filename="inus-export-')
    back = {f.ident: f for f in read_kml(kml.data).features}
    for o in stored:
        f = back[o["event_id"]]
        assert f.properties["object_id"] == o["object_id"] and f.properties["label"] == "vehicle"
        assert f.geometry["coordinates"][:2] == pytest.approx([o["position"]["lon"], o["position"]["lat"]])
        assert f.begin == datetime.fromisoformat(o["first_seen"]) and f.end == datetime.fromisoformat(o["last_seen"])
    zones = env.call("GET", "/api/v1/zones").json["items"]
    assert {z["id"] for z in zones} <= set(back)
    outside = env.call("GET", "/api/v1/overlays/export?format=geojson&start=2026-05-01T00:00:00Z&include=objects")
    assert outside.mimetype == GEOJSON and outside.json["features"] == []
    geo = env.call("GET", f"/api/v1/overlays/export?format=geojson&{window}&include=objects,zones")
    kinds = {f["properties"]["kind"] for f in geo.json["features"]}
    assert kinds == {"object", "zone"}
    # zones exported then imported again keep their rules
    only_zones = env.call("GET", "/api/v1/overlays/export?format=kml&include=zones")
    again = env.upload("target=zones&name=copy", only_zones.data, KML)
    assert again.status_code == 201, again.json
    yard = next(z for z in again.json["zones"] if z["name"] == "copy export Yard")
    assert yard["severity"] == "warning" and yard["created_by"] == "officer1"
    assert env.call("GET", "/api/v1/overlays/export?include=").status_code == 400


def test_an_imported_zone_alerts_like_one_drawn_by_hand(env: Env) -> None:
    ring = [[23.7905, 38.1045], [23.7915, 38.1045], [23.7915, 38.1055], [23.7905, 38.1055], [23.7905, 38.1045]]
    drawn = env.call(
        "POST",
        "/api/v1/zones",
        "officer",
        json={"name": "drawn", "geometry": {"type": "Polygon", "coordinates": [ring]}, "classes": ["person"]},
    )
    assert drawn.status_code == 201, drawn.json
    coords = " ".join(f"{lon},{lat}" for lon, lat in ring)
    imported = env.upload("target=zones&classes=person", kml_doc(polygon("imported", coords)), KML)
    assert imported.status_code == 201, imported.json
    zone_ids = {drawn.json["id"]: "drawn", imported.json["zones"][0]["id"]: "imported"}
    object_id = f"walker-{uuid.uuid4().hex[:6]}"
    base = EXAMPLES[TopicKind.LOCALIZED].model_dump()
    walk = [
        LocalizedObject.model_validate(
            {
                **base,
                "id": uuid.uuid4().hex,
                "timestamp": datetime.now(UTC),
                "source": FixSource.TRACK,
                "object_id": object_id,
                "asset": "uav1",
                "camera": "walk",
                "frame_seq": i,
                "capture_time": T0 + timedelta(hours=1, seconds=i),
                "label": ObjectClass.PERSON,
                "score": 0.9,
                "speed_mps": None,
                "heading_deg": None,
                "position": GeoPosition(lat=38.1050, lon=23.7895 + 1e-4 * i, alt_m=250.0),
            }
        )
        for i in range(30)
    ]
    for info in [env.publisher.publish(topics.localized("uav1", "walk"), m) for m in walk]:
        info.wait_for_publish(5)

    def alerts() -> dict[str, dict[str, Any]]:
        items = env.call("GET", "/api/v1/alerts?open=true").json["items"]
        return {zone_ids[a["zone_id"]]: a for a in items if a.get("zone_id") in zone_ids}

    found = wait_until(lambda: len(alerts()) == 2 and alerts())
    assert {a["kind"] for a in found.values()} == {"zone_entry"}
    assert found["drawn"]["severity"] == found["imported"]["severity"]
    assert found["drawn"]["event_id"] == found["imported"]["event_id"]
    assert found["drawn"]["raised_at"] == found["imported"]["raised_at"]
