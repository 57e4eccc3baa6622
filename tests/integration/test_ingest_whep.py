"""WHEP live video: real aiortc viewers over loopback, one shared encoder, sessions ended by DELETE."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator

import aiohttp
import av
import numpy as np
import pytest
from aiortc import MediaStreamTrack, RTCConfiguration, RTCPeerConnection, RTCSessionDescription
from aiortc.mediastreams import MediaStreamError

from services.ingest.assets import LiveConfig, MpegTsUdpSource
from services.ingest.live import LiveEncoder
from services.ingest.sources import SourceError
from services.ingest.ts_source import TsUdpVideo
from services.ingest.whep import WhepServer
from tests.unit.ingest.ingest_media import frame_image
from tests.unit.ingest.test_ingest_ts_source import Sender, free_udp_port

ORIGIN = "http://127.0.0.1:8080"


@pytest.fixture
def served() -> Iterator[tuple[WhepServer, LiveEncoder]]:
    encoder = LiveEncoder("uav1/rgb", LiveConfig(fps=20, keyframe_interval_s=10))
    encoder.start()
    server = WhepServer({("uav1", "rgb"): encoder}, port=0, cors_origins=(ORIGIN,)).start()
    stop = threading.Event()

    def feed() -> None:
        k = 0
        while not stop.is_set():
            encoder.push(frame_image(k), time.monotonic())
            k += 1
            time.sleep(0.05)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    yield server, encoder
    stop.set()
    feeder.join()
    server.stop()
    encoder.stop()


class Viewer:
    """A WebRTC viewer as a browser would be: recvonly offer, answer from the server, decoded frames."""

    def __init__(self) -> None:
        self.pc = RTCPeerConnection(RTCConfiguration(iceServers=[]))
        self.pc.addTransceiver("video", direction="recvonly")
        self.frames: asyncio.Queue[av.VideoFrame] = asyncio.Queue()
        self.ended = asyncio.Event()
        self.location = ""
        self.readers: list[asyncio.Future[None]] = []

        @self.pc.on("track")
        def on_track(track: MediaStreamTrack) -> None:
            async def read() -> None:
                try:
                    while True:
                        frame = await track.recv()
                        assert isinstance(frame, av.VideoFrame)
                        await self.frames.put(frame)
                except MediaStreamError:
                    self.ended.set()

            self.readers.append(asyncio.ensure_future(read()))

    async def connect(self, session: aiohttp.ClientSession, url: str) -> aiohttp.ClientResponse:
        await self.pc.setLocalDescription(await self.pc.createOffer())
        response = await session.post(
            url, data=self.pc.localDescription.sdp, headers={"Content-Type": "application/sdp", "Origin": ORIGIN}
        )
        if response.status == 201:
            self.location = response.headers["Location"]
            answer = await response.text()
            await self.pc.setRemoteDescription(RTCSessionDescription(sdp=answer, type="answer"))
        return response

    async def frame(self, timeout: float = 10.0) -> av.VideoFrame:
        return await asyncio.wait_for(self.frames.get(), timeout)


def sender_encoders(server: WhepServer) -> tuple[int, int]:
    """aiortc's own per-viewer encoders: how many exist (they packetize) and how many opened a codec."""
    exist = opened = 0
    for session in server.sessions.values():
        for transceiver in session.pc.getTransceivers():
            encoder = getattr(transceiver.sender, "_RTCRtpSender__encoder", None)
            if encoder is not None:
                exist += 1
                opened += getattr(encoder, "codec", None) is not None
    return exist, opened


def test_viewer_receives_decodable_video_and_delete_ends_it(served: tuple[WhepServer, LiveEncoder]) -> None:
    server, encoder = served

    async def scenario() -> None:
        async with aiohttp.ClientSession() as http:
            viewer = Viewer()
            response = await viewer.connect(http, server.url_for("uav1", "rgb"))
            assert response.status == 201 and response.content_type == "application/sdp"
            assert viewer.location.startswith("/whep/uav1/rgb/")
            assert response.headers["Access-Control-Allow-Origin"] == ORIGIN
            assert "Location" in response.headers["Access-Control-Expose-Headers"]
            frame = await viewer.frame()
            image = frame.to_ndarray(format="bgr24")
            assert image.shape == (240, 320, 3)
            assert np.abs(image.astype(int) - 60).mean() < 40  # the grey background, not garbage
            assert server.viewers("uav1", "rgb") == 1
            gone = await http.delete(server.base_url + viewer.location)
            assert gone.status == 200
            await asyncio.wait_for(viewer.ended.wait(), 5)
            assert server.viewers("uav1", "rgb") == 0 and encoder.viewers == 0
            again = await http.delete(server.base_url + viewer.location)
            assert again.status == 404
            await viewer.pc.close()

    asyncio.run(scenario())


def test_two_viewers_share_one_encoder(served: tuple[WhepServer, LiveEncoder]) -> None:
    server, encoder = served

    async def scenario() -> None:
        async with aiohttp.ClientSession() as http:
            first, second = Viewer(), Viewer()
            assert (await first.connect(http, server.url_for("uav1", "rgb"))).status == 201
            await first.frame()
            assert (await second.connect(http, server.url_for("uav1", "rgb"))).status == 201
            await second.frame()  # a late joiner starts at a (forced) keyframe
            for _ in range(5):
                await first.frame()
                await second.frame()
            assert encoder.viewers == 2 and server.viewers("uav1", "rgb") == 2
            assert encoder.codecs_opened == 1
            assert sender_encoders(server) == (2, 0)  # each viewer's sender only packetizes
            assert encoder.keyframes >= 2  # the first frame and the second viewer's
            for viewer in (first, second):
                await http.delete(server.base_url + viewer.location)
                await viewer.pc.close()

    asyncio.run(scenario())


def test_http_errors_and_cors_preflight(served: tuple[WhepServer, LiveEncoder]) -> None:
    server, _ = served

    async def scenario() -> None:
        async with aiohttp.ClientSession() as http:
            sdp = {"Content-Type": "application/sdp"}
            missing = await http.post(server.url_for("uav1", "nope"), data="v=0\r\n", headers=sdp)
            assert missing.status == 404
            wrong_type = await http.post(
                server.url_for("uav1", "rgb"), data="{}", headers={"Content-Type": "text/json"}
            )
            assert wrong_type.status == 415
            bad = await http.post(server.url_for("uav1", "rgb"), data="v=0\r\nm=video 9 nonsense\r\n", headers=sdp)
            assert bad.status == 400
            preflight = await http.options(
                server.url_for("uav1", "rgb"), headers={"Origin": ORIGIN, "Access-Control-Request-Method": "POST"}
            )
            assert preflight.status == 204
            assert preflight.headers["Access-Control-Allow-Origin"] == ORIGIN
            assert "POST" in preflight.headers["Access-Control-Allow-Methods"]
            stranger = await http.options(server.url_for("uav1", "rgb"), headers={"Origin": "http://evil.example"})
            assert "Access-Control-Allow-Origin" not in stranger.headers
            patch = await http.patch(server.url_for("uav1", "rgb") + "/abc", data="", headers=sdp)
            assert patch.status == 405
            assert server.sessions == {}

    asyncio.run(scenario())


def test_a_browser_safe_h264_source_is_relayed_without_an_encoder() -> None:
    port = free_udp_port()
    video = TsUdpVideo(MpegTsUdpSource(kind="mpegts_udp", host="127.0.0.1", port=port), "uav1")
    encoder = LiveEncoder("uav1/rgb", LiveConfig(fps=20))
    encoder.start()
    server = WhepServer({("uav1", "rgb"): encoder}, port=0, cors_origins=(ORIGIN,)).start()
    stop = threading.Event()

    def relay() -> None:
        video.open()
        try:
            while not stop.is_set():
                grab = video.read()
                if grab.packet is not None:
                    encoder.relay(grab.packet, time.monotonic())
        except SourceError:
            pass  # woken at the end
        finally:
            video.close()

    async def scenario() -> None:
        async with aiohttp.ClientSession() as http:
            viewer = Viewer()
            assert (await viewer.connect(http, server.url_for("uav1", "rgb"))).status == 201
            frames = [await viewer.frame() for _ in range(5)]
            assert frames[-1].to_ndarray(format="bgr24").shape == (240, 320, 3)
            assert encoder.codecs_opened == 0 and encoder.frames_encoded == 0 and encoder.frames_relayed >= 5
            assert sender_encoders(server) == (1, 0)
            await http.delete(server.base_url + viewer.location)
            await viewer.pc.close()

    with Sender(port):
        relaying = threading.Thread(target=relay, daemon=True)
        relaying.start()
        try:
            asyncio.run(scenario())
        finally:
            stop.set()
            video.wake()
            relaying.join(5)
            server.stop()
            encoder.stop()
