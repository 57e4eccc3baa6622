"""Wiring of the ingest service: assets from the YAML file -> sources, pose buffers, cameras, WHEP, commands.

Connections: one service bus (presence = the service's availability; commands, MQTT telemetry and the
simulator's frames come in on it; acks go out on it) and one bus per asset ingest owns (presence = the
asset's status with an offline last will; its frames and telemetry go out on it). Simulated assets are the
simulator's own: ingest only relays their frames to live video.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime

from services.ingest.alignment import PoseBuffer
from services.ingest.analysis import AnalysisPublisher
from services.ingest.assets import (
    FILE_TELEMETRY,
    AssetConfig,
    CameraConfig,
    DeviceSource,
    FileSource,
    FixedTelemetry,
    ImagesSource,
    KlvUdpTelemetry,
    MavlinkUdpTelemetry,
    MpegTsUdpSource,
    MqttTelemetry,
    SimSource,
    StreamKlvTelemetry,
    StreamSource,
)
from services.ingest.assets_loader import LoadedAssets
from services.ingest.commands import CameraTarget, CommandHandler
from services.ingest.config import IngestSettings
from services.ingest.live import LiveEncoder
from services.ingest.mavlink_out import AutopilotLink
from services.ingest.pipeline import CameraPipeline
from services.ingest.pointing import in_ellipsoid_heights
from services.ingest.recorder.disk import DiskProbe, disk_space
from services.ingest.recorder.files import CameraFolder
from services.ingest.recorder.recorder import CameraRecorder
from services.ingest.sources import CaptureVideo, FileVideo, ImageFolder, PushedFrames, VideoSource
from services.ingest.status import AssetReporter
from services.ingest.telemetry_sources import FileTelemetry, UdpTelemetry, fixed_pose, fixed_sample
from services.ingest.ts_source import TsUdpVideo
from services.ingest.whep import WhepServer
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetStatus
from shared.contracts.commands import CommandAck
from shared.contracts.events import ObjectEvent
from shared.contracts.frames import FrameHeader
from shared.contracts.recordings import RecordingSegment
from shared.contracts.telemetry import Telemetry
from shared.contracts.topics import CommandKind
from shared.geometry.camera import Intrinsics

logger = logging.getLogger(__name__)

SERVICE = "ingest"
CHECK_S = 1.0


@dataclass
class AssetRuntime:
    """Everything running for one asset."""

    cfg: AssetConfig
    poses: PoseBuffer | None
    bus: Bus | None
    reporter: AssetReporter
    pipelines: list[CameraPipeline] = field(default_factory=list)
    udp: UdpTelemetry | None = None
    files: FileTelemetry | None = None
    autopilot: AutopilotLink | None = None
    fixed_next: float = 0.0


def make_source(loaded: LoadedAssets, camera: CameraConfig) -> VideoSource:
    """The video source of a camera (not the simulator's; see :class:`PushedFrames`)."""
    src = camera.source
    grey = camera.modality == "thermal"
    if isinstance(src, FileSource):
        return FileVideo(src, loaded.resolve(src.path), grey=grey)
    if isinstance(src, StreamSource | DeviceSource):
        return CaptureVideo(src, grey=grey)
    if isinstance(src, ImagesSource):
        return ImageFolder(src, loaded.resolve(src.folder), grey=grey)
    raise ValueError(f"no direct source for {src.kind}")


class IngestService:
    """Runs every configured asset until stopped."""

    def __init__(
        self,
        settings: IngestSettings,
        bus_settings: BusSettings,
        loaded: LoadedAssets,
        *,
        disk_probe: DiskProbe = disk_space,
    ) -> None:
        self.settings = settings
        self.disk_probe = disk_probe
        """How recorders learn the recordings disk's room (a test fills a disk through it)."""
        self.bus_settings = bus_settings
        self.loaded = loaded
        self.bus = Bus(bus_settings, service=SERVICE, instance=settings.instance)
        self.assets: dict[str, AssetRuntime] = {}
        self.encoders: dict[tuple[str, str], LiveEncoder] = {}
        self.targets: dict[tuple[str, str], CameraTarget] = {}
        self.recorders: dict[tuple[str, str], CameraRecorder] = {}
        for cfg in loaded.config.assets:
            self.assets[cfg.name] = self._build_asset(cfg)
        token = settings.whep_token.get_secret_value() if settings.whep_token is not None else None
        self.whep = WhepServer(
            self.encoders,
            host=settings.whep_host,
            port=settings.whep_port,
            public_url=settings.whep_public_url,
            cors_origins=tuple(settings.cors_origins),
            token=token,
            ice_servers=tuple(settings.ice_servers),
            recordings=settings.recordings_dir,
        )
        self.commands = CommandHandler(SERVICE, self.targets, self._publish_ack)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._housekeeping, name="ingest-status", daemon=True)

    # --- building -----------------------------------------------------------------------------

    def _poses(self, cfg: AssetConfig) -> PoseBuffer | None:
        if cfg.simulated:
            return None
        fixed = fixed_pose(cfg.telemetry) if isinstance(cfg.telemetry, FixedTelemetry) else None
        return PoseBuffer(
            max_gap_s=cfg.pose_max_gap_s,
            max_extrapolation_s=cfg.pose_max_extrapolation_s,
            max_age_s=cfg.pose_max_age_s,
            fixed=fixed,
            prepare=_heights(cfg),
        )

    def _build_asset(self, cfg: AssetConfig) -> AssetRuntime:
        poses = self._poses(cfg)
        reporter = AssetReporter(cfg, [], poses)
        bus = None
        if not cfg.simulated:
            bus = Bus(
                self.bus_settings,
                service=SERVICE,
                instance=self.settings.instance,
                presence=reporter.presence(),
                persistent=False,
                client_id=f"{SERVICE}-{self.settings.instance}-asset-{cfg.name}",
            )
        rt = AssetRuntime(cfg, poses, bus, reporter)
        self._build_telemetry(rt)
        if cfg.autopilot is not None:
            send = rt.udp.sendto if rt.udp is not None and isinstance(cfg.telemetry, MavlinkUdpTelemetry) else None
            rt.autopilot = AutopilotLink(cfg.autopilot, send)
        for camera in cfg.cameras:
            pipeline = self._build_camera(rt, camera)
            rt.pipelines.append(pipeline)
            if not cfg.simulated and cfg.commands == "ingest":
                self.targets[(cfg.name, camera.name)] = CameraTarget(cfg, camera, pipeline, poses, rt.autopilot)
        reporter.pipelines = rt.pipelines
        return rt

    def _build_telemetry(self, rt: AssetRuntime) -> None:
        telemetry, poses = rt.cfg.telemetry, rt.poses
        if poses is None:
            return
        if isinstance(telemetry, MavlinkUdpTelemetry | KlvUdpTelemetry):
            rt.udp = UdpTelemetry(rt.cfg.name, telemetry, poses, functools.partial(self._publish_telemetry, rt))
        elif isinstance(telemetry, FILE_TELEMETRY):
            rt.files = FileTelemetry(rt.cfg.name, telemetry, self.loaded.resolve(telemetry.path), poses)
        elif isinstance(telemetry, MqttTelemetry):
            self.bus.subscribe(topics.telemetry(rt.cfg.name), functools.partial(self._on_telemetry, poses))

    def _build_camera(self, rt: AssetRuntime, camera: CameraConfig) -> CameraPipeline:
        asset = rt.cfg.name
        key = (asset, camera.name)
        live = None
        if camera.live.enabled:
            live = self.encoders[key] = LiveEncoder(
                f"{asset}/{camera.name}", camera.live, threads=self.settings.encoder_threads
            )
        calibration = self.loaded.calibrations.get(key)
        cache: dict[tuple[int, int], Intrinsics | None] = {}

        def intrinsics(width: int, height: int) -> Intrinsics | None:
            if (width, height) not in cache:
                cache[(width, height)] = self.loaded.intrinsics(asset, camera, width, height)
            return cache[(width, height)]

        source: VideoSource
        publisher = None
        if isinstance(camera.source, SimSource):
            pushed = PushedFrames(
                f"simulator {asset}/{camera.name}", timeout_s=camera.stall_timeout_s, grey=camera.modality == "thermal"
            )
            self.bus.subscribe(topics.frames(asset, camera.name), functools.partial(self._on_sim_frame, pushed))
            source = pushed
        else:
            source = self._source(rt, camera)
            assert rt.bus is not None
            calibration_id = None
            if calibration is not None and camera.calibration is not None:
                calibration_id = (calibration.camera or camera.calibration.stem)[:128]
            publisher = AnalysisPublisher(
                asset=asset,
                camera=camera.name,
                publish=rt.bus.publish_frame,
                poses=rt.poses,
                intrinsics=intrinsics,
                calibration=calibration_id,
                jpeg_quality=camera.jpeg_quality,
                analysis_width=camera.analysis_width,
                queue_frames=camera.queue_frames,
                pose_wait_s=rt.cfg.pose_wait_s,
            )
        return CameraPipeline(
            asset,
            camera,
            source,
            intrinsics=intrinsics,
            publisher=publisher,
            live=live,
            on_capture=functools.partial(self._on_capture, rt) if rt.files is not None else None,
            on_change=functools.partial(self._publish_status, rt),
            nominal_size=(calibration.width, calibration.height) if calibration is not None else None,
            recorder=self.recorders.get(key),
        )

    def _recorder(self, rt: AssetRuntime, camera: CameraConfig) -> CameraRecorder | None:
        """The camera's recorder, where ingest records and the source is H.264 (remuxed, never re-encoded)."""
        root = self.settings.recordings_dir
        if root is None or not camera.recording.enabled or not isinstance(camera.source, MpegTsUdpSource):
            return None
        recorder = CameraRecorder(
            CameraFolder(root, rt.cfg.name, camera.name),
            camera.recording,
            announce=functools.partial(self._publish_segment, rt),
            url_for=self._segment_url,
            on_change=functools.partial(self._publish_status, rt),
            probe=self.disk_probe,
        )
        self.recorders[(rt.cfg.name, camera.name)] = recorder
        return recorder

    def _source(self, rt: AssetRuntime, camera: CameraConfig) -> VideoSource:
        if isinstance(camera.source, MpegTsUdpSource):
            on_telemetry = None
            if isinstance(rt.cfg.telemetry, StreamKlvTelemetry):
                on_telemetry = functools.partial(self._on_stream_telemetry, rt)
            grey = camera.modality == "thermal"
            tap = self._recorder(rt, camera)
            return TsUdpVideo(camera.source, rt.cfg.name, grey=grey, on_telemetry=on_telemetry, tap=tap)
        return make_source(self.loaded, camera)

    # --- bus callbacks ------------------------------------------------------------------------

    def _on_stream_telemetry(self, rt: AssetRuntime, sample: Telemetry) -> None:
        if rt.poses is not None:
            rt.poses.add(sample)
        self._publish_telemetry(rt, sample)

    def _on_telemetry(self, poses: PoseBuffer, delivery: Delivery) -> None:
        if isinstance(delivery.message, Telemetry):
            poses.add(delivery.message)

    def _on_object_event(self, delivery: Delivery) -> None:
        """An object event holds its camera's recording around what it saw (the event retention)."""
        event = delivery.message
        if isinstance(event, ObjectEvent):
            recorder = self.recorders.get((event.asset, event.camera))
            if recorder is not None:
                recorder.holds.hold(event.first_seen, event.last_seen)

    def _segment_url(self, relative: str) -> str:
        return self.whep.recording_url(relative)

    def _publish_segment(self, rt: AssetRuntime, segment: RecordingSegment) -> None:
        if rt.bus is not None:
            rt.bus.publish(topics.recordings(segment.asset, segment.camera), segment)

    def _on_sim_frame(self, source: PushedFrames, delivery: Delivery) -> None:
        if isinstance(delivery.message, FrameHeader) and isinstance(delivery.data, bytes):
            source.push(delivery.data, delivery.message.frame.capture_time)

    def _on_capture(self, rt: AssetRuntime, t: datetime) -> None:
        if rt.files is not None:
            rt.files.replay_until(t, functools.partial(self._publish_telemetry, rt))

    def _publish_telemetry(self, rt: AssetRuntime, sample: Telemetry) -> None:
        if rt.bus is not None and rt.bus.connected:
            prepare = rt.poses.prepare if rt.poses is not None else None  # the asset's, made once
            rt.bus.publish(topics.telemetry(rt.cfg.name), sample if prepare is None else prepare(sample))

    def _publish_status(self, rt: AssetRuntime) -> None:
        bus = rt.bus
        if bus is not None and bus.connected:
            topic = topics.asset_status(rt.cfg.name)
            rt.reporter.maybe_publish(lambda s: bus.publish(topic, s), self.settings.status_interval_s)

    def _publish_ack(self, ack: CommandAck) -> None:
        self.bus.publish(topics.command_ack(ack.asset, ack.camera), ack)

    # --- lifecycle ----------------------------------------------------------------------------

    def _retime(self, rt: AssetRuntime, now: datetime) -> None:
        """Move a recorded flight played on the wall-clock timeline, video and telemetry file alike, to now."""
        videos = [
            p.worker.source
            for p in rt.pipelines
            if isinstance(p.cfg.source, FileSource) and p.cfg.source.timeline == "wall"
        ]
        starts = [v.cfg.start_time for v in videos if isinstance(v, FileVideo) and v.cfg.start_time is not None]
        if not starts:
            return
        shift = now - min(starts)
        for video in videos:
            if isinstance(video, FileVideo):
                video.retime(shift)
        if rt.files is not None:
            rt.files.shift(shift)
        logger.info("%s: recording re-timed to the wall clock (%+.1f s)", rt.cfg.name, shift.total_seconds())

    def start(self, connect_timeout_s: float = 0.0) -> IngestService:
        """Read telemetry files, re-time recordings played as if live, connect, serve WHEP, start every camera.

        ``connect_timeout_s``: wait up to this long for the broker before the cameras start (a recording
        played once loses no frame to the connection); 0: start them at once (live sources).
        """
        for rt in self.assets.values():
            if rt.files is not None:
                rt.files.read()
        now = datetime.now(UTC)
        for rt in self.assets.values():
            self._retime(rt, now)
            if rt.files is not None:
                rt.files.load()
        self.whep.start()
        for (asset, camera), _ in self.encoders.items():
            for pipeline in self.assets[asset].pipelines:
                if pipeline.name == camera:
                    pipeline.whep_url = self.whep.url_for(asset, camera)
        self.bus.subscribe(topics.Filters.commands(CommandKind.ZOOM), self.commands.handle)
        self.bus.subscribe(topics.Filters.commands(CommandKind.POINT), self.commands.handle)
        if self.recorders:
            self.bus.subscribe(topics.Filters.OBJECT_EVENTS, self._on_object_event)
        self.bus.start()
        for rt in self.assets.values():
            if rt.bus is not None:
                rt.bus.start()
            if rt.udp is not None:
                rt.udp.start()
        if connect_timeout_s > 0:
            self.wait_connected(connect_timeout_s)
        for rt in self.assets.values():
            for pipeline in rt.pipelines:
                pipeline.start()
        self._thread.start()
        logger.info(
            "ingest %s: %d assets, %d live cameras", self.settings.instance, len(self.assets), len(self.encoders)
        )
        return self

    def wait_connected(self, timeout: float = 10.0) -> bool:
        """Whether the service bus and every asset bus connected within ``timeout``."""
        deadline = time.monotonic() + timeout
        buses = [self.bus] + [rt.bus for rt in self.assets.values() if rt.bus is not None]
        return all(b.wait_connected(max(0.0, deadline - time.monotonic())) for b in buses)

    def stop(self) -> None:
        """Stop cameras, telemetry and WHEP; say every owned asset and the service offline."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(3.0)
        for rt in self.assets.values():
            for pipeline in rt.pipelines:
                pipeline.worker.request_stop()  # all at once: blocked reads end in parallel
        for rt in self.assets.values():
            for pipeline in rt.pipelines:
                pipeline.stop()
            if rt.udp is not None:
                rt.udp.stop()
            if rt.autopilot is not None:
                rt.autopilot.close()
        self.whep.stop()
        for rt in self.assets.values():
            if rt.bus is not None:
                rt.bus.stop()
        self.bus.stop()
        logger.info(
            "ingest %s carried out commands per issuer: %s", self.settings.instance, dict(self.commands.by_issuer)
        )

    def run(self, stop: threading.Event) -> None:
        """Block until ``stop`` is set."""
        stop.wait()

    def status(self, asset: str) -> AssetStatus:
        """The current status of one asset (what would be published now)."""
        return self.assets[asset].reporter.status()

    def _housekeeping(self) -> None:
        while not self._stop.wait(CHECK_S):
            now = time.monotonic()
            for rt in self.assets.values():
                self._publish_status(rt)
                telemetry = rt.cfg.telemetry
                if isinstance(telemetry, FixedTelemetry) and rt.poses is not None and now >= rt.fixed_next:
                    rt.fixed_next = now + telemetry.publish_every_s
                    assert rt.poses.fixed is not None
                    self._publish_telemetry(rt, fixed_sample(rt.cfg.name, rt.poses.fixed, datetime.now(UTC)))


def _heights(cfg: AssetConfig) -> Callable[[Telemetry], Telemetry] | None:
    """Where the asset file gives the asset's ground, its samples in ellipsoidal heights (see
    :func:`services.ingest.pointing.in_ellipsoid_heights`); without one, heights stay as the source reports them."""
    return functools.partial(in_ellipsoid_heights, ground=cfg.ground) if "ground" in cfg.model_fields_set else None
