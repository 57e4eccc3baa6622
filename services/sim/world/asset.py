"""Live simulated camera assets: as real sensors on the network (``output: stream``), or straight on the bus.

Run one asset with ``python -m services.sim.world.asset --asset uav1`` (or ``mast1``, ``uav2``).

``stream`` (what the demo runs): the asset is a source ingest opens like a real one. Its camera sends H.264
in MPEG-TS over UDP to ``video_udp`` with a MISB ST 0601 KLV packet per frame (capture time and reported
pose), and a UAV sends its reported telemetry as MAVLink 2 to ``mavlink_udp``; ingest decodes, aligns and
publishes frames, telemetry and the asset's status. ``bus``: the asset publishes analysis frames (JPEG, the
true capture time and the *reported* pose interpolated to it), telemetry (optionally also MAVLink over UDP)
and its retained status itself. Either way, zoom and point commands on the bus move the simulated camera and
are acknowledged by it.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import socket
import threading
import time
from datetime import UTC, datetime, timedelta
from typing import Literal, Protocol

import cv2
import numpy as np
from pydantic import AwareDatetime, Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.sim.world.config import WorldConfig
from services.sim.world.pacing import RenderedFrame, RenderLead
from services.sim.world.presets import PRESETS, SimCamera
from services.sim.world.render import RenderOptions
from services.sim.world.scene import World, get_world
from services.sim.world.simcam import SimulatedCamera
from services.sim.world.stream import CameraStream, frame_klv
from services.sim.world.telemetry import TelemetryNoise, TelemetrySample, as_msl, to_contract
from shared.bus import Bus, BusSettings, Delivery
from shared.bus.presence import Presence
from shared.contracts import topics
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState
from shared.contracts.base import Message
from shared.contracts.commands import AckStatus, CommandAck, PointCommand, ZoomCommand
from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPosition,
    GimbalAttitude,
    Pose,
    VelocityNED,
)
from shared.contracts.frames import FrameEncoding, FrameHeader, FrameRef, PoseQuality
from shared.contracts.telemetry import Telemetry
from shared.contracts.topics import CommandKind
from shared.geometry.ground import pixels_to_ground
from shared.media.udp import parse_address
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.sample import to_unix_us
from shared.runtime import settings_or_exit

logger = logging.getLogger(__name__)

SERVICE = "sim-world"
BOOT_LEAD_S = 60.0


class WorldAssetSettings(BaseSettings):
    """A live simulated camera asset (environment prefix ``INUS_SIM_WORLD_``)."""

    model_config = SettingsConfigDict(env_prefix="INUS_SIM_WORLD_", extra="forbid", env_nested_delimiter="__")

    asset: str = Field("uav1", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Asset to run (uav1, uav2, mast1)")
    seed: int = Field(7, ge=0, title="World seed")
    night: bool = Field(False, title="Night variant")
    sensor_noise: bool = Field(True, title="Add sensor noise to frames")
    jpeg_quality: int = Field(85, ge=30, le=100, title="JPEG quality of analysis frames")
    start_s: float = Field(0.0, ge=0.0, title="World time at start (s), where no epoch is given")
    epoch: AwareDatetime | None = Field(
        None,
        title="When world time 0 was (UTC): one for every simulated asset of a world, so that all show an actor in "
        "one place at one time (None: start_s before this process started)",
    )
    status_period_s: float = Field(5.0, gt=0.0, le=300.0, title="How often the retained status is refreshed (s)")
    output: Literal["bus", "stream"] = Field(
        "bus", title="stream: video to video_udp, telemetry to mavlink_udp (ingest publishes); bus: publish here"
    )
    video_udp: str | None = Field(
        None, pattern=r"^[^:]+:\d{1,5}$", title="host:port the camera streams MPEG-TS to (a second camera: port + 1)"
    )
    video_bits_per_pixel: float = Field(0.4, gt=0.01, le=4.0, title="H.264 bit rate per pixel and frame")
    mavlink_udp: str | None = Field(
        None, pattern=r"^[^:]+:\d{1,5}$", title="host:port to send MAVLink 2 to (bus output: as well)"
    )
    whep_base_url: str | None = Field(
        None, pattern=r"^https?://", title="Base URL of the ingest WHEP server that serves this asset's video"
    )
    telemetry: TelemetryNoise = Field(default_factory=TelemetryNoise, title="Reported-telemetry imperfections")

    @model_validator(mode="after")
    def _check(self) -> WorldAssetSettings:
        if self.output == "stream" and self.video_udp is None:
            raise ValueError("output stream sends the video somewhere: give video_udp (host:port)")
        return self


class Publisher(Protocol):
    """What an asset needs of the bus (return values are not used)."""

    def publish_frame(self, header: FrameHeader, image: bytes) -> object: ...

    def publish(
        self, topic: str, message: Message, *, qos: int | None = None, retain: bool | None = None
    ) -> object: ...


def asset_kind(cam: SimCamera) -> AssetKind:
    """UAV or fixed camera."""
    return AssetKind.UAV if cam.platform == "uav" else AssetKind.FIXED_CAMERA


def cameras_of(asset: str) -> list[SimCamera]:
    """Presets of one asset; KeyError when there are none."""
    cams = [c for c in PRESETS.values() if c.asset == asset]
    if not cams:
        raise KeyError(f"no simulated asset {asset!r}; known: {', '.join(sorted({c.asset for c in PRESETS.values()}))}")
    return cams


def asset_status(
    cams: list[SimCamera],
    state: Availability,
    dropped: dict[str, int] | None = None,
    last_telemetry: datetime | None = None,
    reason: str | None = None,
    whep_base_url: str | None = None,
) -> AssetStatus:
    """The retained status message of a simulated asset (``whep_base_url``: where ingest serves its video)."""
    infos = [
        CameraInfo(
            camera=c.spec.name,
            modality=c.spec.modality,
            width=c.spec.width,
            height=c.spec.height,
            stream=StreamState.OK if state is Availability.ONLINE else StreamState.FAILED,
            frames_dropped=(dropped or {}).get(c.spec.name, 0),
            whep_url=f"{whep_base_url.rstrip('/')}/whep/{c.asset}/{c.spec.name}" if whep_base_url else None,
        )
        for c in cams
    ]
    return AssetStatus(
        asset=cams[0].asset,
        kind=asset_kind(cams[0]),
        state=state,
        cameras=infos,
        last_telemetry=last_telemetry,
        reason=reason,
    )


def asset_presence(cams: list[SimCamera], whep_base_url: str | None = None) -> Presence:
    """Retained online status on connect, offline as the last will."""
    return Presence(
        topics.asset_status(cams[0].asset),
        lambda: asset_status(cams, Availability.ONLINE, whep_base_url=whep_base_url),
        lambda: asset_status(
            cams, Availability.OFFLINE, reason="simulator stopped or connection lost", whep_base_url=whep_base_url
        ),
    )


def _lerp_angle(a: float, b: float, f: float) -> float:
    d = (b - a + 180.0) % 360.0 - 180.0
    return (a + f * d + 180.0) % 360.0 - 180.0


def interpolated_pose(samples: list[TelemetrySample], t: float) -> tuple[Pose, PoseQuality, float] | None:
    """Reported pose at world time ``t`` from samples (by their stamps), as an ingest would interpolate it."""
    if not samples:
        return None
    ordered = sorted(samples, key=lambda s: s.t_stamp)
    stamps = [s.t_stamp for s in ordered]
    i = int(np.searchsorted(stamps, t))
    if 0 < i < len(ordered):
        a, b = ordered[i - 1], ordered[i]
        f = (t - a.t_stamp) / max(b.t_stamp - a.t_stamp, 1e-9)
        quality = PoseQuality.INTERPOLATED
    else:
        a = b = ordered[min(i, len(ordered) - 1)]
        f = 0.0
        quality = PoseQuality.EXTRAPOLATED
    ra, rb = a.reported, b.reported
    pa, pb = ra.platform, rb.platform
    ga, gb = ra.gimbal, rb.gimbal
    va, vb = ra.velocity_ned, rb.velocity_ned
    pose = Pose(
        position=GeoPosition(
            lat=ra.lat + f * (rb.lat - ra.lat),
            lon=ra.lon + f * (rb.lon - ra.lon),
            alt_m=ra.h + f * (rb.h - ra.h),
            alt_ref=AltitudeReference.ELLIPSOID,
        ),
        platform=Attitude(
            yaw_deg=_lerp_angle(pa.yaw_deg, pb.yaw_deg, f),
            pitch_deg=pa.pitch_deg + f * (pb.pitch_deg - pa.pitch_deg),
            roll_deg=pa.roll_deg + f * (pb.roll_deg - pa.roll_deg),
        ),
        gimbal=GimbalAttitude(
            yaw_deg=_lerp_angle(ga.yaw_deg, gb.yaw_deg, f),
            pitch_deg=ga.pitch_deg + f * (gb.pitch_deg - ga.pitch_deg),
            roll_deg=_lerp_angle(ga.roll_deg, gb.roll_deg, f),
            frame=AngleFrame.PLATFORM,
        ),
        camera=CameraState(
            zoom=b.zoom if f > 0.5 else a.zoom,
            hfov_deg=b.hfov_deg if f > 0.5 else a.hfov_deg,
            vfov_deg=b.vfov_deg if f > 0.5 else a.vfov_deg,
        ),
        velocity=VelocityNED(
            north=va[0] + f * (vb[0] - va[0]), east=va[1] + f * (vb[1] - va[1]), down=va[2] + f * (vb[2] - va[2])
        ),
    )
    return pose, quality, min(abs(t - a.t_stamp), abs(t - b.t_stamp))


class CameraAsset:
    """One simulated asset (a UAV or the mast) with its camera(s), driven by world time."""

    def __init__(
        self, world: World, cams: list[SimCamera], bus: Publisher, settings: WorldAssetSettings, epoch: datetime
    ) -> None:
        self.world = world
        self.name = cams[0].asset
        self.cams = cams
        self.bus = bus
        self.settings = settings
        self.epoch = epoch
        options = RenderOptions(night=settings.night, sensor_noise=settings.sensor_noise)
        self.sims = {c.spec.name: SimulatedCamera(world, c, settings.seed, options, settings.telemetry) for c in cams}
        self.primary = self.sims[cams[0].spec.name]
        self.lock = threading.Lock()
        self.seq = dict.fromkeys(self.sims, 0)
        self.dropped = dict.fromkeys(self.sims, 0)
        self.last_telemetry: datetime | None = None
        self._udp: tuple[socket.socket, tuple[str, int]] | None = None
        if settings.mavlink_udp:
            host, port = settings.mavlink_udp.rsplit(":", 1)
            self._udp = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM), (host, int(port)))
        self._mavlink = MavlinkEncoder(system_id=1)
        self.streams: dict[str, CameraStream] = {}
        if settings.output == "stream":
            assert settings.video_udp is not None
            video_host, video_port = parse_address(settings.video_udp)
            for i, c in enumerate(cams):
                pixels = c.spec.width * c.spec.height * c.spec.fps
                bitrate = max(100, round(pixels * settings.video_bits_per_pixel / 1000))
                size = (c.spec.width, c.spec.height)
                self.streams[c.spec.name] = CameraStream((video_host, video_port + i), size, c.spec.fps, bitrate)
        self._last_system_time = -math.inf
        self._start_wall = time.monotonic()
        self._t0 = settings.start_s
        """World time when the run started (s)."""

    # --- publishing ---------------------------------------------------------------------------

    def _render(self, camera: str, t: float) -> tuple[np.ndarray, tuple[Pose, PoseQuality, float] | None]:
        """The frame of ``camera`` at world time ``t`` and the reported pose interpolated to it."""
        sim = self.sims[camera]
        with self.lock:
            frame = sim.frame(self.seq[camera], t)
            rate = sim.telemetry.noise.rate_hz
            k0 = math.floor(t * rate)
            near = [sim.telemetry.sample(k) for k in range(k0 - 3, k0 + 4)]
        return frame.result.image, interpolated_pose(near, t)

    def render_for_stream(self, camera: str, t: float) -> RenderedFrame:
        """The frame of ``camera`` at world time ``t`` with its KLV packet, ready to be sent at ``t``."""
        image, pose = self._render(camera, t)
        capture = self.epoch + timedelta(seconds=t)
        klv = None if pose is None else frame_klv(self.name, pose[0], capture, self.world.cfg.geoid_undulation_m)
        return RenderedFrame(t, image, klv)

    def send_frame(self, camera: str, frame: RenderedFrame) -> int:
        """Encode and send a rendered frame on the camera's stream; returns its PTS."""
        pts = self.streams[camera].write(frame.image, frame.t, frame.klv)
        self.seq[camera] += 1
        return pts

    def publish_frame(self, camera: str, t: float) -> FrameHeader:
        """Render, encode and publish the frame of ``camera`` at world time ``t``."""
        sim = self.sims[camera]
        image, pose = self._render(camera, t)
        ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.settings.jpeg_quality])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        spec = sim.cam.spec
        ref = FrameRef(
            asset=self.name,
            camera=camera,
            seq=self.seq[camera],
            capture_time=self.epoch + timedelta(seconds=t),
            width=spec.width,
            height=spec.height,
            channels=1 if spec.modality == "thermal" else 3,
            pose=None if pose is None else pose[0],
            pose_quality=PoseQuality.MISSING if pose is None else pose[1],
            pose_age_s=None if pose is None else pose[2],
        )
        header = FrameHeader(frame=ref, encoding=FrameEncoding.JPEG)
        self.bus.publish_frame(header, jpeg.tobytes())
        self.seq[camera] += 1
        return header

    def publish_telemetry(self, k: int) -> TelemetrySample:
        """Send reported telemetry sample ``k`` of the asset's primary camera: on the bus (bus output), and as
        MAVLink where asked."""
        with self.lock:
            sample = self.primary.telemetry.sample(k)
        message = to_contract(sample, self.name, self.epoch)
        if not self.streams:
            self.bus.publish(topics.telemetry(self.name), message)
        self.last_telemetry = message.sample_time
        if self._udp is not None:
            self._send_mavlink(sample, message)
        return sample

    def _send_mavlink(self, sample: TelemetrySample, message: Telemetry) -> None:
        assert self._udp is not None
        sock, addr = self._udp
        msl = as_msl(message, self.world.cfg.geoid_undulation_m)
        boot = round((sample.t_stamp - self._t0 + BOOT_LEAD_S) * 1000)  # since the simulated autopilot booted
        frames = []
        if sample.t_stamp - self._last_system_time >= 1.0:
            self._last_system_time = sample.t_stamp
            utc = to_unix_us(self.epoch + timedelta(seconds=sample.t_stamp))
            frames.append(self._mavlink.system_time(boot, time_unix_us=utc))
        frames += self._mavlink.telemetry_frames(msl, boot, home_alt_msl_m=msl.home_alt_m)
        for f in frames:
            sock.sendto(f, addr)

    def close(self) -> None:
        """End the video streams."""
        for stream in self.streams.values():
            stream.close()

    def publish_status(self) -> None:
        """Refresh the retained online status (frames dropped, newest telemetry)."""
        self.bus.publish(
            topics.asset_status(self.name),
            asset_status(
                self.cams,
                Availability.ONLINE,
                self.dropped,
                self.last_telemetry,
                whep_base_url=self.settings.whep_base_url,
            ),
        )

    # --- commands -----------------------------------------------------------------------------

    def on_command(self, delivery: Delivery) -> None:
        """Apply a zoom or point command addressed to one of this asset's cameras and acknowledge it."""
        msg = delivery.message
        if not isinstance(msg, ZoomCommand | PointCommand):
            return
        sim = self.sims.get(msg.camera)
        kind = CommandKind.ZOOM if isinstance(msg, ZoomCommand) else CommandKind.POINT
        if sim is None:
            self._ack(msg.id, kind, msg.camera, AckStatus.REJECTED, f"no camera {msg.camera!r} on {self.name}")
            return
        with self.lock:
            status, reason = self._apply(sim, msg)
        logger.info("%s/%s: %s command %s issued by %r: %s", self.name, msg.camera, kind, msg.id, msg.issued_by, status)
        self._ack(msg.id, kind, msg.camera, status, reason)

    def _apply(self, sim: SimulatedCamera, msg: ZoomCommand | PointCommand) -> tuple[AckStatus, str | None]:
        rig = sim.rig
        if isinstance(msg, ZoomCommand):
            applied = rig.set_zoom(msg.zoom)
            note = None if applied == msg.zoom else f"zoom limited to {applied:g}"
            return AckStatus.DONE, note
        if msg.location is not None:
            loc = msg.location
            h = loc.alt_m if loc.alt_m is not None else float(self.world.ground_height(loc.lat, loc.lon))
            if not math.isfinite(h):
                return AckStatus.REJECTED, "location outside the simulated ground"
            rig.point_at(loc.lat, loc.lon, h)
            return AckStatus.DONE, None
        assert msg.pixel is not None
        view = rig.view_at(self.world_time())
        fix = pixels_to_ground(view.pose, view.intrinsics, np.array([[msg.pixel.u, msg.pixel.v]]), self.world.ground)
        if not fix.valid[0]:
            return AckStatus.REJECTED, "the pixel does not see the ground"
        rig.point_at(float(fix.lat[0]), float(fix.lon[0]), float(fix.h[0]))
        return AckStatus.DONE, None

    def _ack(self, command_id: str, kind: CommandKind, camera: str, status: AckStatus, reason: str | None) -> None:
        ack = CommandAck.answer(command_id, kind, self.name, camera, status, SERVICE, reason)
        self.bus.publish(topics.command_ack(self.name, camera), ack)

    # --- real time ----------------------------------------------------------------------------

    def world_time(self) -> float:
        """World time now (s)."""
        return self._t0 + (time.monotonic() - self._start_wall)

    def run(self, stop: threading.Event) -> None:
        """Publish frames and telemetry in real time until ``stop``; late frame ticks are dropped and counted."""
        started = datetime.now(UTC)
        self._start_wall = time.monotonic()
        if self.settings.epoch is not None:  # the world's own clock, shared with the other simulated assets
            self.epoch = self.settings.epoch
            self._t0 = (started - self.settings.epoch).total_seconds()
        else:
            self.epoch = started - timedelta(seconds=self.settings.start_s)
            self._t0 = self.settings.start_s
        t0 = self._t0
        fps = {name: sim.cam.spec.fps for name, sim in self.sims.items()}
        rate = self.primary.telemetry.noise.rate_hz
        next_frame = dict.fromkeys(self.sims, 0)
        next_tel = math.ceil(t0 * rate)
        next_status = 0.0
        delay = self.settings.telemetry.delay_s
        lead = RenderLead(fps)
        ready: dict[str, RenderedFrame] = {}
        while not stop.is_set():
            now = self.world_time()
            while (next_tel / rate) + delay <= now:
                self.publish_telemetry(next_tel)
                next_tel += 1
            for name in self.sims:
                if name in ready:
                    if ready[name].t <= now:
                        self.send_frame(name, ready.pop(name))
                    continue
                tick = next_frame[name]
                t = t0 + tick / fps[name]
                if t - lead.of(name) <= now:
                    late = max(0, int((now - t) * fps[name]))
                    if late:
                        self.dropped[name] += late
                    t_frame = t0 + (tick + late) / fps[name]
                    next_frame[name] = tick + late + 1
                    if not self.streams:
                        self.publish_frame(name, t_frame)
                        continue
                    drawing = time.monotonic()
                    frame = self.render_for_stream(name, t_frame)
                    lead.took(name, time.monotonic() - drawing)
                    if t_frame <= self.world_time():
                        self.send_frame(name, frame)
                    else:
                        ready[name] = frame
            if now >= next_status and not self.streams:
                self.publish_status()
                next_status = now + self.settings.status_period_s
            frames_due = [ready[n].t if n in ready else t0 + next_frame[n] / fps[n] - lead.of(n) for n in self.sims]
            due = min([*frames_due, next_tel / rate + delay])
            stop.wait(max(0.0, due - self.world_time()))


def main(argv: list[str] | None = None) -> None:  # pragma: no cover - needs a broker and signals
    """Run one simulated camera asset until SIGINT or SIGTERM."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--asset", help="asset to run (overrides INUS_SIM_WORLD_ASSET)")
    parser.add_argument("--night", action="store_true", help="night variant")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO)
    bus_settings = settings_or_exit("sim world", BusSettings)
    overrides: dict[str, object] = {}
    if args.asset:
        overrides["asset"] = args.asset
    if args.night:
        overrides["night"] = True
    settings = WorldAssetSettings(**overrides)  # type: ignore[arg-type]
    try:
        cams = cameras_of(settings.asset)
    except KeyError as exc:
        parser.error(str(exc))
    cv2.setNumThreads(1)
    world = get_world(WorldConfig(seed=settings.seed))
    _ = world.textures
    # streaming, the asset is ingest's (its status with it); on the bus, the simulator is the asset
    presence = None if settings.output == "stream" else asset_presence(cams, settings.whep_base_url)
    bus = Bus(bus_settings, service=SERVICE, instance=settings.asset, presence=presence)
    asset = CameraAsset(world, cams, bus, settings, datetime.now(UTC) - timedelta(seconds=settings.start_s))
    for cam in cams:
        for kind in (CommandKind.ZOOM, CommandKind.POINT):
            bus.subscribe(topics.command(cam.asset, cam.spec.name, kind), asset.on_command)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    bus.start()
    if not bus.wait_connected(15.0):
        logger.warning("%s: broker not reachable yet (%s); publishing once it is", settings.asset, bus.last_error)
    logger.info("simulated asset %s running (%s)", settings.asset, ", ".join(c.key for c in cams))
    try:
        asset.run(stop)
    finally:
        asset.close()
        bus.stop()


if __name__ == "__main__":
    main()
