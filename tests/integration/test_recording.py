"""Recording end to end: ingest records an H.264 + KLV camera, the back end indexes it and exports a clip whose
KLV the platform's own reader reads back; a disk below its floor stops recording while live frames go on.

Real pieces: Mosquitto, nx-27017, ingest (UDP MPEG-TS source, its HTTP server with a token), the back end over HTTP.
"""

from __future__ import annotations

import io
import json
import socket
import threading
import urllib.error
import urllib.parse
import urllib.request
import uuid
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import av
import numpy as np
import pytest

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.server import HttpServer
from services.backend.service import Backend
from services.ingest.assets_loader import parse_assets
from services.ingest.config import IngestSettings
from services.ingest.recorder.disk import DiskSpace
from services.ingest.service import IngestService
from services.stack.servers import free_port
from shared.bus import BusSettings
from shared.contracts.recordings import RecordingState
from shared.media.h264 import H264Settings
from shared.media.mpegts import TsReader, TsWriter
from shared.media.udp import DatagramSink
from shared.protocols.klv_stream import KlvStreamReader
from tests.fixtures.mosquitto import DevBroker
from tests.integration.test_ingest_service import Watcher
from tests.unit.ingest.recording_media import klv_at

pytestmark = pytest.mark.broker
TOKEN = "Rec-upstream-token-8Jd2w"
ADMIN = "recording-admin-pass-44"
FPS = 10.0


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class Sender:
    """Streams H.264 with ST 0601 KLV (stamped with the wall clock) to a UDP port in real time."""

    def __init__(self, port: int) -> None:
        self.sink = DatagramSink(("127.0.0.1", port))
        self.writer = TsWriter(self.sink, (160, 96), H264Settings(fps=FPS, bitrate_kbps=300, keyframe_interval_s=0.5))
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        k = 0
        while not self.stop.wait(1 / FPS):
            image = np.full((96, 160, 3), 40, np.uint8)
            image[:, (4 * k) % 160] = 250
            self.writer.write(image, k / FPS, klv_at(datetime.now(UTC)))
            k += 1

    def __enter__(self) -> Sender:
        self.thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop.set()
        self.thread.join(2)
        self.writer.close()
        self.sink.close()


def assets(port: int) -> str:
    return f"""
version: 1
assets:
  - name: uav1
    kind: uav
    telemetry: {{kind: stream_klv}}
    cameras:
      - name: rgb
        source: {{kind: mpegts_udp, host: 127.0.0.1, port: {port}}}
        recording: {{segment_s: 2}}
"""


@pytest.fixture(scope="module")
def whep_port() -> int:
    """Ingest's HTTP port (WHEP and recorded segments), chosen first: the back end may call only that origin."""
    return free_port()


def ingest(broker: DevBroker, folder: Path, port: int, free: float, whep: int) -> IngestService:
    settings = IngestSettings(
        instance=f"rec{uuid.uuid4().hex[:6]}", whep_port=whep, whep_token=TOKEN, recordings_dir=folder / "rec"
    )
    loaded = parse_assets(assets(port), folder / "assets.yaml")
    probe = lambda _p: DiskSpace(total=10**12, free=int(free * 10**12))  # noqa: E731
    service = IngestService(settings, BusSettings(url=broker.url), loaded, disk_probe=probe).start()
    assert service.wait_connected(5)
    return service


@pytest.fixture
def backend(mqtt_dev_broker: DevBroker, mongo_uri: str, whep_port: int) -> Iterator[tuple[str, str]]:
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=f"rec_{uuid.uuid4().hex[:12]}",
        admin_password=ADMIN,
        server="werkzeug",
        port=0,
        instance=f"rec{uuid.uuid4().hex[:6]}",
        token_cache_s=0,
        ingest_batch_wait_ms=1,
        whep_upstream_token=TOKEN,
        ingest_origins=[f"http://127.0.0.1:{whep_port}"],
    )
    service = Backend(settings, BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)).start()
    http = HttpServer(service.app, settings).start()
    try:
        assert service.bus.wait_connected(10)
        login = service.app.test_client().post("/api/v1/auth/login", json={"username": "admin", "password": ADMIN})
        yield http.url, login.get_json()["token"]
    finally:
        http.stop()
        service.stop()


def get(base: str, token: str, path: str, **query: str) -> tuple[int, bytes, dict[str, str]]:
    url = f"{base}{path}?{urllib.parse.urlencode(query)}"
    request = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"})
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, response.read(), dict(response.headers)
    except urllib.error.HTTPError as exc:
        with exc:
            return exc.code, exc.read(), dict(exc.headers)


def test_a_recorded_camera_is_indexed_and_exported_with_its_klv(
    mqtt_dev_broker: DevBroker, backend: tuple[str, str], tmp_path: Path, whep_port: int
) -> None:
    base, token = backend
    port = free_udp_port()
    began = datetime.now(UTC)
    service = ingest(mqtt_dev_broker, tmp_path, port, free=0.5, whep=whep_port)
    try:
        with Sender(port):
            window = {
                "start": (began - timedelta(minutes=1)).isoformat(),
                "end": (began + timedelta(minutes=5)).isoformat(),
            }

            def indexed() -> list[dict[str, object]]:
                status, body, _ = get(base, token, "/api/v1/recordings/uav1/rgb", **window)
                return json.loads(body)["items"] if status == 200 else []

            assert wait_until(lambda: len(indexed()) >= 2, timeout=30), "no two segments indexed"
            assert service.recorders[("uav1", "rgb")].state[0] is RecordingState.RECORDING
        items = indexed()
        served = service.whep.recording_url(service.recorders[("uav1", "rgb")].segments[0].relative)
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(served, timeout=10)
        assert refused.value.code == 401  # ingest serves segments to the token holder (the back end) only
        wrong = urllib.request.Request(served.replace(".ts", ".tsx"), headers={"Authorization": f"Bearer {TOKEN}"})
        with pytest.raises(urllib.error.HTTPError) as unknown:
            urllib.request.urlopen(wrong, timeout=10)
        assert unknown.value.code == 404
        start = datetime.fromisoformat(str(items[0]["start"])) + timedelta(seconds=0.5)
        end = datetime.fromisoformat(str(items[1]["end"])) - timedelta(seconds=0.5)
        status, clip, headers = get(
            base, token, "/api/v1/recordings/uav1/rgb/clip", start=start.isoformat(), end=end.isoformat()
        )
        assert status == 200 and headers["Content-Type"] == "video/mp2t"
        reader = TsReader(io.BytesIO(clip))
        klv = KlvStreamReader()
        stamps = [ls.precision_time_us for unit in reader.klv() for _, ls in klv.feed(unit.data)]
        reader.close()
        assert len(stamps) >= 10
        assert all(start - timedelta(seconds=1) <= datetime.fromtimestamp(s / 1e6, UTC) < end for s in stamps if s)
        status, mp4, headers = get(
            base, token, "/api/v1/recordings/uav1/rgb/clip", start=start.isoformat(), end=end.isoformat(), format="mp4"
        )
        assert status == 200 and headers["Content-Type"] == "video/mp4"
        with av.open(io.BytesIO(mp4)) as container:
            assert sum(1 for _ in container.decode(video=0)) >= 10
        status, body, headers = get(
            base, token, "/api/v1/recordings/uav1/rgb/objects", start=start.isoformat(), end=end.isoformat()
        )
        assert status == 200 and json.loads(body)["type"] == "FeatureCollection"
        missing = get(
            base, token, "/api/v1/recordings/uav1/rgb/clip", start="2020-01-01T00:00:00Z", end="2020-01-01T00:01:00Z"
        )
        assert missing[0] == 404
    finally:
        service.stop()


def test_a_disk_below_its_floor_stops_recording_with_an_alert_and_live_frames_go_on(
    mqtt_dev_broker: DevBroker, backend: tuple[str, str], tmp_path: Path, whep_port: int
) -> None:
    base, token = backend
    port = free_udp_port()
    watcher = Watcher(mqtt_dev_broker.url).watch("uav1", "rgb")
    service = ingest(mqtt_dev_broker, tmp_path, port, free=0.01, whep=whep_port)
    try:
        with Sender(port):

            def reported() -> RecordingState | None:
                status = watcher.latest_status()
                return status.cameras[0].recording if status is not None and status.cameras else None

            assert wait_until(lambda: reported() is RecordingState.DISK_LOW, timeout=20)
            before = len(watcher.frames)
            assert wait_until(lambda: len(watcher.frames) >= before + 5, timeout=10), "live frames stopped"

            def alerted() -> bool:
                status, body, _ = get(base, token, "/api/v1/alerts")
                return status == 200 and any(a["kind"] == "recording_stopped" for a in json.loads(body)["items"])

            assert wait_until(alerted, timeout=10), "no recording_stopped alert"
        assert not list((tmp_path / "rec").rglob("*.ts"))
    finally:
        service.stop()
        watcher.bus.stop()
