"""The back end's WHEP proxy: a viewer reaches ingest's live video on the back end's origin with its own token.

Real pieces: the back end over HTTP (nx-27017, Mosquitto), ingest's WHEP server with a token, an aiortc viewer.
"""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time
import urllib.error
import urllib.request
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import aiohttp
import numpy as np
import pytest

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.server import HttpServer
from services.backend.service import Backend
from services.ingest.assets import LiveConfig
from services.ingest.live import LiveEncoder
from services.ingest.whep import WhepServer
from shared.bus import BusSettings
from shared.contracts import topics
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState
from tests.fixtures.mosquitto import DevBroker
from tests.fixtures.mqtt import Probe
from tests.integration.test_ingest_whep import Viewer
from tests.unit.ingest.ingest_media import frame_image

ADMIN_PASSWORD = "proxy-admin-password-71"
VIEWER_PASSWORD = "proxy-onlooker-pass-72"
UPSTREAM_TOKEN = "Wq8-proxy-upstream-Zt4k"
ASSETS = ("uav1", "uav2", "uav3", "uav4", "uav5")
"""uav1: served; uav2: an ingest with another token; uav3: nothing listening; uav4: listening, never answering;
uav5: a status (forged on the bus) naming a server that is not one of the back end's ingest origins."""


@dataclass
class Proxy:
    """The back end, its viewer's token, and the ingest WHEP server behind it."""

    url: str
    token: str
    whep: WhepServer
    stranger: socket.socket
    """Listens where uav5's forged status points, to show that nothing came."""

    def call(self, method: str, path: str, body: bytes | None = None, media: str | None = None) -> tuple[int, Any]:
        """One request with the viewer's token: status and the JSON error (or the raw body of a success)."""
        headers = {"Authorization": f"Bearer {self.token}", **({"Content-Type": media} if media else {})}
        request = urllib.request.Request(self.url + path, data=body, headers=headers, method=method)
        try:
            with urllib.request.urlopen(request, timeout=30) as response:
                return response.status, response.read()
        except urllib.error.HTTPError as exc:
            with exc:
                return exc.code, (exc.headers, json.loads(exc.read()))


def _status(asset: str, whep_url: str) -> AssetStatus:
    camera = CameraInfo(camera="rgb", width=320, height=240, stream=StreamState.OK, whep_url=whep_url)
    return AssetStatus(asset=asset, kind=AssetKind.UAV, state=Availability.ONLINE, cameras=[camera])


@pytest.fixture(scope="module")
def proxy(mqtt_dev_broker: DevBroker, mongo_uri: str) -> Iterator[Proxy]:
    encoder = LiveEncoder("uav1/rgb", LiveConfig(fps=20, keyframe_interval_s=10))
    encoder.start()
    whep = WhepServer({("uav1", "rgb"): encoder}, port=0, token=UPSTREAM_TOKEN).start()
    other = WhepServer({("uav2", "rgb"): encoder}, port=0, token="another-ingest-token-9Qx").start()
    dead = socket.socket()
    dead.bind(("127.0.0.1", 0))
    dead_port = dead.getsockname()[1]
    dead.close()
    silent = socket.socket()
    silent.bind(("127.0.0.1", 0))
    silent.listen(8)  # accepts in the kernel, never answers
    stranger = socket.socket()
    stranger.bind(("127.0.0.1", 0))
    stranger.listen(8)
    stranger.settimeout(0.5)
    stop = threading.Event()

    def feed() -> None:
        k = 0
        while not stop.is_set():
            encoder.push(frame_image(k), time.monotonic())
            k += 1
            time.sleep(0.05)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=f"proxy_{uuid.uuid4().hex[:12]}",
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        port=0,
        instance=f"proxy{uuid.uuid4().hex[:6]}",
        token_cache_s=0,
        ingest_batch_wait_ms=1,
        whep_upstream_token=UPSTREAM_TOKEN,
        whep_upstream_timeout_s=1.0,
        ingest_origins=[
            whep.url_for("uav1", "rgb"),
            other.url_for("uav2", "rgb"),
            f"http://127.0.0.1:{dead_port}",
            f"http://127.0.0.1:{silent.getsockname()[1]}",
        ],
    )
    # session_expiry_s=0: this one-off back end leaves no offline member in the share group behind it
    backend = Backend(settings, BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)).start()
    http = HttpServer(backend.app, settings).start()
    publisher = Probe("proxy-publisher")
    publisher.connect(mqtt_dev_broker.host, mqtt_dev_broker.port)
    try:
        assert backend.bus.wait_connected(10), backend.bus.last_error
        urls = {
            "uav1": whep.url_for("uav1", "rgb"),
            "uav2": other.url_for("uav2", "rgb"),
            "uav3": f"http://127.0.0.1:{dead_port}/whep/uav3/rgb",
            "uav4": f"http://127.0.0.1:{silent.getsockname()[1]}/whep/uav4/rgb",
            "uav5": f"http://127.0.0.1:{stranger.getsockname()[1]}/whep/uav5/rgb",
        }
        for asset in ASSETS:
            publisher.publish(topics.asset_status(asset), _status(asset, urls[asset]).to_json(), retain=True)
        client = backend.app.test_client()
        admin = client.post("/api/v1/auth/login", json={"username": "admin", "password": ADMIN_PASSWORD}).get_json()
        made = client.post(
            "/api/v1/users",
            json={"username": "watcher", "role": "viewer", "password": VIEWER_PASSWORD},
            headers={"Authorization": f"Bearer {admin['token']}"},
        )
        assert made.status_code == 201, made.get_json()
        login = client.post("/api/v1/auth/login", json={"username": "watcher", "password": VIEWER_PASSWORD})
        token = login.get_json()["token"]
        stored = wait_until(
            lambda: (
                len(client.get("/api/v1/assets", headers={"Authorization": f"Bearer {token}"}).get_json()["items"])
                == len(ASSETS)
            ),
            timeout=10,
        )
        assert stored, "the asset statuses were not stored"
        yield Proxy(http.url, token, whep, stranger)
    finally:
        for asset in ASSETS:
            publisher.publish(topics.asset_status(asset), b"", retain=True)
        publisher.close()
        http.stop()
        backend.stop()
        stop.set()
        feeder.join()
        silent.close()
        stranger.close()
        other.stop()
        whep.stop()
        encoder.stop()


def test_a_viewer_watches_through_the_back_end_and_leaves_by_its_location(proxy: Proxy) -> None:
    async def scenario() -> None:
        auth = {"Authorization": f"Bearer {proxy.token}"}
        async with aiohttp.ClientSession(headers=auth) as http:
            viewer = Viewer()
            response = await viewer.connect(http, f"{proxy.url}/whep/uav1/rgb")
            assert response.status == 201, await response.text()
            assert response.content_type == "application/sdp"
            assert "connect-src 'self';" in response.headers["Content-Security-Policy"]
            session = viewer.location.rsplit("/", 1)[-1]
            assert viewer.location == f"/whep/uav1/rgb/{session}"  # on the back end's origin
            frame = await viewer.frame()
            image = frame.to_ndarray(format="bgr24")
            assert image.shape == (240, 320, 3) and np.abs(image.astype(int) - 60).mean() < 40
            assert proxy.whep.viewers("uav1", "rgb") == 1
            trickle = await http.patch(
                proxy.url + viewer.location,
                data=b"a=end-of-candidates\r\n",
                headers={"Content-Type": "application/trickle-ice-sdpfrag"},
            )
            assert trickle.status == 405 and trickle.headers["Allow"] == "DELETE"  # ingest takes no trickle
            assert (await trickle.json())["error"]["code"] == "video_refused"
            gone = await http.delete(proxy.url + viewer.location)
            assert gone.status == 204
            await asyncio.wait_for(viewer.ended.wait(), 5)
            assert proxy.whep.viewers("uav1", "rgb") == 0
            again = await http.delete(proxy.url + viewer.location)
            assert again.status == 404 and (await again.json())["error"]["code"] == "not_found"
            await viewer.pc.close()

    asyncio.run(scenario())


def test_the_proxy_checks_the_officers_token_before_anything_else(proxy: Proxy) -> None:
    for token in ("", "inus_not-a-token"):
        request = urllib.request.Request(
            proxy.url + "/whep/uav1/rgb",
            data=b"v=0\r\n",
            headers={"Content-Type": "application/sdp", **({"Authorization": f"Bearer {token}"} if token else {})},
            method="POST",
        )
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(request, timeout=10)
        assert refused.value.code == 401
    assert proxy.whep.viewers("uav1", "rgb") == 0


@pytest.mark.parametrize(
    ("path", "status", "code"),
    [
        ("/whep/uav9/rgb", 404, "not_found"),  # no such asset
        ("/whep/uav1/thermal", 404, "not_found"),  # no such camera
        ("/whep/uav2/rgb", 502, "bad_gateway"),  # its ingest refuses the back end's token
        ("/whep/uav3/rgb", 502, "bad_gateway"),  # nothing listens where its status says
        ("/whep/uav4/rgb", 504, "gateway_timeout"),  # it never answers: the proxy's timeout
    ],
)
def test_unknown_cameras_and_dead_upstreams_get_clean_json_errors(
    proxy: Proxy, path: str, status: int, code: str
) -> None:
    started = time.monotonic()
    got, (_headers, body) = proxy.call("POST", path, b"v=0\r\nm=video 9 UDP/TLS/RTP/SAVPF 96\r\n", "application/sdp")
    assert (got, body["error"]["code"]) == (status, code), body
    assert time.monotonic() - started < 5.0
    assert "Traceback" not in body["error"]["message"]


def test_a_status_naming_a_server_off_the_ingest_origins_is_refused_and_nothing_is_sent_there(proxy: Proxy) -> None:
    got, (_headers, body) = proxy.call("POST", "/whep/uav5/rgb", b"v=0\r\n", "application/sdp")
    assert (got, body["error"]["code"]) == (502, "bad_gateway"), body
    with pytest.raises(TimeoutError):
        proxy.stranger.accept()  # no connection came: neither the offer nor the upstream token left


def test_a_bad_offer_is_the_ingests_400_and_a_wrong_media_type_is_refused_here(proxy: Proxy) -> None:
    got, (_headers, body) = proxy.call("POST", "/whep/uav1/rgb", b"v=0\r\n", "application/sdp")
    assert got == 400 and body["error"]["code"] == "video_refused" and "video section" in body["error"]["message"]
    got, (_headers, body) = proxy.call("POST", "/whep/uav1/rgb", b"{}", "application/json")
    assert got == 415 and body["error"]["code"] == "unsupported_media_type"
