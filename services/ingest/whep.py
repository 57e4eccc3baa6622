"""The WHEP endpoints (one per camera) for the workstation's live video, served with aiohttp and aiortc.

``GET /recordings/{asset}/{camera}/{day}/{segment}.ts`` serves a recorded segment (same token) to the back
end, which cuts clips from them (docs/recording.md).

``POST /whep/{asset}/{camera}`` with an SDP offer (``application/sdp``) answers 201 with the SDP answer and a
``Location`` naming the session; ``DELETE`` on that location ends it. ICE is not trickled (the answer holds
every candidate; PATCH is refused with 405). CORS answers the configured web UI origins. No STUN server is
used unless configured: aiortc's default would reach out to a public one.
"""

from __future__ import annotations

import asyncio
import logging
import secrets
import threading
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path

from aiohttp import web
from aiortc import RTCConfiguration, RTCIceServer, RTCPeerConnection, RTCRtpSender, RTCSessionDescription

from services.ingest.live import LiveEncoder, PacketTrack
from services.ingest.recorder.files import resolve

logger = logging.getLogger(__name__)

Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]
_MIME = {"h264": "video/H264", "vp8": "video/VP8"}
ALLOW = "OPTIONS, POST"
SESSION_ALLOW = "OPTIONS, DELETE, PATCH"


@dataclass
class _Session:
    key: tuple[str, str]
    pc: RTCPeerConnection
    track: PacketTrack


class WhepServer:
    """Serves every camera's live encoder over WHEP from its own thread and event loop."""

    def __init__(
        self,
        encoders: dict[tuple[str, str], LiveEncoder],
        *,
        host: str = "127.0.0.1",
        port: int = 8889,
        public_url: str | None = None,
        cors_origins: tuple[str, ...] = (),
        token: str | None = None,
        ice_servers: tuple[str, ...] = (),
        recordings: Path | None = None,
    ) -> None:
        self.encoders = encoders
        self.recordings = recordings
        self.host = host
        self.port = port
        self.public_url = public_url
        self.cors_origins = cors_origins
        self.token = token
        self.ice_servers = ice_servers
        self.sessions: dict[str, _Session] = {}
        self.loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._ready = threading.Event()
        self._stopped: asyncio.Event | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._serve, name="whep", daemon=True)

    # --- lifecycle ----------------------------------------------------------------------------

    def start(self, timeout: float = 10.0) -> WhepServer:
        """Start serving; returns once listening (raises the bind error, if any)."""
        self._thread.start()
        if not self._ready.wait(timeout):
            raise TimeoutError("WHEP server did not start")
        if self._error is not None:
            raise self._error
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Close every session and stop serving."""
        loop, stopped = self.loop, self._stopped
        if loop is not None and stopped is not None and not loop.is_closed():
            loop.call_soon_threadsafe(stopped.set)
        if self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def base_url(self) -> str:
        """Where the endpoints are reached from outside (``public_url``, else the bound address)."""
        if self.public_url:
            return self.public_url.rstrip("/")
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}"

    def url_for(self, asset: str, camera: str) -> str:
        """The WHEP endpoint URL of one camera."""
        return f"{self.base_url}/whep/{asset}/{camera}"

    def recording_url(self, relative: str) -> str:
        """Where a recorded segment (its path under the recordings folder) is fetched."""
        return f"{self.base_url}/recordings/{relative}"

    def viewers(self, asset: str, camera: str) -> int:
        """Open sessions of one camera."""
        return sum(1 for s in list(self.sessions.values()) if s.key == (asset, camera))

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        self.loop = loop
        try:
            loop.run_until_complete(self._main())
        except BaseException as exc:  # reported to start() or logged; the thread must end cleanly
            self._error = exc
            self._ready.set()
            logger.exception("WHEP server stopped with an error")
        finally:
            loop.close()

    async def _main(self) -> None:
        self._stopped = asyncio.Event()
        app = web.Application(middlewares=[self._cors], client_max_size=256 * 1024)
        app.router.add_route("OPTIONS", "/whep/{asset}/{camera}", self._options)
        app.router.add_post("/whep/{asset}/{camera}", self._post)
        app.router.add_route("OPTIONS", "/whep/{asset}/{camera}/{session}", self._options)
        app.router.add_delete("/whep/{asset}/{camera}/{session}", self._delete)
        app.router.add_route("PATCH", "/whep/{asset}/{camera}/{session}", self._patch)
        app.router.add_get("/healthz", self._health)
        app.router.add_get("/recordings/{relative:.+}", self._segment)
        self._runner = web.AppRunner(app, access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        addresses = self._runner.addresses
        if addresses:
            self.port = int(addresses[0][1])
        logger.info("WHEP endpoints at %s/whep/{asset}/{camera}", self.base_url)
        self._ready.set()
        await self._stopped.wait()
        for session_id in list(self.sessions):
            await self._close(session_id)
        await self._runner.cleanup()

    # --- HTTP ---------------------------------------------------------------------------------

    @web.middleware
    async def _cors(self, request: web.Request, handler: Handler) -> web.StreamResponse:
        try:
            response = await handler(request)
        except web.HTTPException as exc:
            response = exc
        origin = request.headers.get("Origin")
        if origin and ("*" in self.cors_origins or origin in self.cors_origins):
            response.headers["Access-Control-Allow-Origin"] = origin
            response.headers["Access-Control-Expose-Headers"] = "Location, ETag, Link"
            response.headers["Vary"] = "Origin"
        return response

    def _authorized(self, request: web.Request) -> bool:
        if self.token is None:
            return True
        return secrets.compare_digest(request.headers.get("Authorization", ""), f"Bearer {self.token}")

    async def _options(self, request: web.Request) -> web.Response:
        allow = SESSION_ALLOW if "session" in request.match_info else ALLOW
        headers = {"Allow": allow, "Accept-Post": "application/sdp"}
        if request.headers.get("Origin"):
            headers["Access-Control-Allow-Methods"] = allow
            headers["Access-Control-Allow-Headers"] = "Content-Type, Authorization, If-Match"
            headers["Access-Control-Max-Age"] = "600"
        return web.Response(status=204, headers=headers)

    async def _health(self, _request: web.Request) -> web.Response:
        return web.json_response({"cameras": len(self.encoders), "sessions": len(self.sessions)})

    async def _segment(self, request: web.Request) -> web.StreamResponse:
        if not self._authorized(request):
            return web.Response(status=401, headers={"WWW-Authenticate": "Bearer"}, text="bearer token required\n")
        path = resolve(self.recordings, request.match_info["relative"]) if self.recordings is not None else None
        if path is None:
            return web.Response(status=404, text="no such recorded segment\n")
        return web.FileResponse(path, headers={"Content-Type": "video/mp2t"})

    async def _patch(self, _request: web.Request) -> web.Response:
        return web.Response(status=405, headers={"Allow": "DELETE"}, text="trickle ICE is not supported\n")

    async def _post(self, request: web.Request) -> web.Response:
        key = (request.match_info["asset"], request.match_info["camera"])
        encoder = self.encoders.get(key)
        if encoder is None:
            return web.Response(status=404, text=f"no live video for {key[0]}/{key[1]}\n")
        if not self._authorized(request):
            return web.Response(status=401, headers={"WWW-Authenticate": "Bearer"}, text="bearer token required\n")
        if request.content_type != "application/sdp":
            return web.Response(status=415, text="send the SDP offer as application/sdp\n")
        if self.viewers(*key) >= encoder.cfg.max_viewers:
            return web.Response(status=503, headers={"Retry-After": "10"}, text="too many viewers\n")
        offer = await request.text()
        pc = RTCPeerConnection(RTCConfiguration(iceServers=[RTCIceServer(u) for u in self.ice_servers]))
        try:
            answer, track = await self._negotiate(pc, encoder, offer)
        except Exception as exc:  # a malformed offer raises from deep inside aiortc; answer 400, go on
            logger.warning("WHEP %s/%s: cannot answer an offer: %s", *key, exc)
            await pc.close()
            return web.Response(status=400, text=f"cannot answer the offer: {exc}\n")
        session_id = secrets.token_hex(12)
        self.sessions[session_id] = _Session(key, pc, track)

        @pc.on("connectionstatechange")
        async def _state() -> None:
            if pc.connectionState in ("failed", "closed"):
                await self._close(session_id)

        location = f"/whep/{key[0]}/{key[1]}/{session_id}"
        logger.info("WHEP %s/%s: session %s opened (%d viewers)", *key, session_id, self.viewers(*key))
        return web.Response(
            status=201,
            body=answer.encode(),
            content_type="application/sdp",
            headers={"Location": location, "ETag": f'"{session_id}"'},
        )

    async def _negotiate(self, pc: RTCPeerConnection, encoder: LiveEncoder, offer: str) -> tuple[str, PacketTrack]:
        """Answer an offer with the camera's shared track; raises ValueError when it cannot."""
        if "m=video" not in offer:
            raise ValueError("the offer has no video section")
        assert self.loop is not None
        track = encoder.attach(self.loop)
        try:
            # The transceiver and its codec preference must exist before the offer is applied: aiortc
            # picks the codecs of an m-line when it matches the offer to a transceiver.
            transceiver = pc.addTransceiver(track, direction="sendonly")
            mime = _MIME[encoder.cfg.codec]
            codecs = [c for c in RTCRtpSender.getCapabilities("video").codecs if c.mimeType in (mime, "video/rtx")]
            transceiver.setCodecPreferences(codecs)
            transceiver.sender._send_keyframe = encoder.request_keyframe  # type: ignore[method-assign]
            await pc.setRemoteDescription(RTCSessionDescription(sdp=offer, type="offer"))
            await pc.setLocalDescription(await pc.createAnswer())
            sdp = pc.localDescription.sdp
            if "m=video 0 " in sdp or f"{mime.split('/')[1]}/90000" not in sdp:
                raise ValueError(f"the offer does not accept {mime} (packetization-mode 1 for H.264)")
        except Exception:
            track.stop()
            raise
        return sdp, track

    async def _delete(self, request: web.Request) -> web.Response:
        if not self._authorized(request):
            return web.Response(status=401, headers={"WWW-Authenticate": "Bearer"}, text="bearer token required\n")
        session_id = request.match_info["session"]
        session = self.sessions.get(session_id)
        key = (request.match_info["asset"], request.match_info["camera"])
        if session is None or session.key != key:
            return web.Response(status=404, text="no such session\n")
        await self._close(session_id)
        return web.Response(status=200)

    async def _close(self, session_id: str) -> None:
        session = self.sessions.pop(session_id, None)
        if session is None:
            return
        session.track.stop()
        await session.pc.close()
        logger.info("WHEP %s/%s: session %s closed", *session.key, session_id)
