"""The asset configuration file's schema: assets, their cameras, video and telemetry sources (YAML)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field, model_validator

from shared.contracts.assets import AssetKind
from shared.contracts.common import AltitudeReference, AngleFrame

logger = logging.getLogger(__name__)

Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")]
Port = Annotated[int, Field(ge=1, le=65535)]


class _Strict(BaseModel):
    """Every section refuses unknown keys and is frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


# --- video sources --------------------------------------------------------------------------------


class FileSource(_Strict):
    """A video file read with OpenCV (any container FFmpeg reads)."""

    kind: Literal["file"] = Field(title="Video file")
    path: Path = Field(title="Video file (relative to the assets file)")
    loop: bool = Field(default=False, title="Start again at the end")
    realtime: bool = Field(default=True, title="Pace frames at the file's frame rate (off: as fast as decoded)")
    start_time: AwareDatetime | None = Field(
        default=None, title="UTC time of the first frame (recorded flights); None: the wall clock at start"
    )
    rate: float = Field(default=1.0, gt=0, le=100, title="Playback speed when paced (2: twice as fast as recorded)")
    timeline: Literal["recorded", "wall"] = Field(
        default="recorded",
        title="recorded: frames keep start_time + media time; wall: the recording, and the asset's telemetry "
        "file with it, re-timed to the wall clock when ingest starts (as if live)",
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.timeline == "wall":
            if self.start_time is None:
                raise ValueError("timeline wall re-times a recorded flight: give start_time (its first frame)")
            if self.loop or not self.realtime or self.rate != 1.0:
                raise ValueError("timeline wall plays once, in real time: loop off, realtime on, rate 1")
        return self


class StreamSource(_Strict):
    """A network stream (RTSP, HTTP MJPEG/HLS...) read with OpenCV's FFmpeg back end."""

    kind: Literal["stream"] = Field(title="Network stream")
    url: str = Field(pattern=r"^(rtsp|rtsps|rtmp|http|https|udp|srt)://", title="Stream URL")
    open_timeout_s: float = Field(default=10.0, gt=0, le=120, title="Give up opening after (s)")
    read_timeout_s: float = Field(default=5.0, gt=0, le=120, title="Give up a read after (s)")


class DeviceSource(_Strict):
    """A V4L2 capture device."""

    kind: Literal["device"] = Field(title="V4L2 device")
    device: str = Field(pattern=r"^(/dev/video\d+|\d+)$", title="Device path (/dev/videoN) or index")
    width: int | None = Field(default=None, gt=0, le=16384, title="Requested width (px)")
    height: int | None = Field(default=None, gt=0, le=16384, title="Requested height (px)")
    fps: float | None = Field(default=None, gt=0, le=240, title="Requested frame rate")


class ImagesSource(_Strict):
    """A folder of images (a dataset sequence), read in sorted file-name order."""

    kind: Literal["images"] = Field(title="Image folder")
    folder: Path = Field(title="Folder (relative to the assets file)")
    pattern: str = Field(default="*", min_length=1, title="Glob of the image files")
    fps: float = Field(default=10.0, gt=0, le=240, title="Frames per second to play them at")
    loop: bool = Field(default=False, title="Start again after the last image")
    realtime: bool = Field(default=True, title="Pace images at fps (off: as fast as decoded)")
    start_time: AwareDatetime | None = Field(default=None, title="UTC time of the first image; None: wall clock")


class MpegTsUdpSource(_Strict):
    """An MPEG transport stream pushed over UDP (unicast or a multicast group): H.264 video, and MISB ST 0601
    KLV beside it where the sender muxes it (STANAG 4609, as ISR drones and video encoders send it)."""

    kind: Literal["mpegts_udp"] = Field(title="MPEG-TS over UDP")
    host: str = Field(default="0.0.0.0", title="Address to listen on (the interface, for a multicast group)")
    port: Port = Field(title="UDP port to listen on")
    group: str | None = Field(
        default=None, pattern=r"^(22[4-9]|23\d)(\.\d{1,3}){3}$", title="IPv4 multicast group to join (None: unicast)"
    )
    timeout_s: float = Field(
        default=5.0, gt=0, le=120, title="No datagram, or nothing that makes a frame, this long: lost"
    )


class SimSource(_Strict):
    """A simulated camera: the simulator publishes frames, telemetry, status and acks itself as the asset.

    Ingest relays the simulator's frames to live video (WHEP) only.
    """

    kind: Literal["sim"] = Field(title="Simulated camera (frames from the bus)")


VideoSource = Annotated[
    FileSource | StreamSource | DeviceSource | ImagesSource | MpegTsUdpSource | SimSource, Field(discriminator="kind")
]


# --- telemetry sources ----------------------------------------------------------------------------


class MavlinkUdpTelemetry(_Strict):
    """MAVLink 2 datagrams received on a UDP port."""

    kind: Literal["mavlink_udp"] = Field(title="MAVLink over UDP")
    host: str = Field(default="0.0.0.0", title="Address to listen on")
    port: Port = Field(default=14550, title="UDP port to listen on")
    system_id: int | None = Field(default=None, ge=1, le=255, title="MAVLink system to read (None: the first seen)")


def _time_offset() -> Any:
    """The ``time_offset_s`` field of every telemetry file."""
    return Field(
        default=0.0, ge=-86_400, le=86_400, title="Added to every sample time (s): the log's clock against the video's"
    )


class TlogTelemetry(_Strict):
    """A MAVLink telemetry log (.tlog)."""

    kind: Literal["tlog"] = Field(title="MAVLink .tlog file")
    path: Path = Field(title="tlog file (relative to the assets file)")
    time_offset_s: float = _time_offset()


class KlvFileTelemetry(_Strict):
    """MISB ST 0601 KLV from a file: a raw KLV stream or an MPEG-TS with a KLV data stream (the video's own)."""

    kind: Literal["klv_file"] = Field(title="KLV or MPEG-TS file")
    path: Path = Field(title="File (relative to the assets file)")
    time_offset_s: float = _time_offset()


class DataFlashTelemetry(_Strict):
    """An ArduPilot onboard log (DataFlash .BIN)."""

    kind: Literal["dataflash"] = Field(title="ArduPilot DataFlash .BIN file")
    path: Path = Field(title="BIN file (relative to the assets file)")
    time_offset_s: float = _time_offset()


class UlogTelemetry(_Strict):
    """A PX4 flight log (.ulg)."""

    kind: Literal["ulog"] = Field(title="PX4 ULog file")
    path: Path = Field(title="ULog file (relative to the assets file)")
    time_offset_s: float = _time_offset()


class KlvUdpTelemetry(_Strict):
    """MISB ST 0601 KLV received on a UDP port, raw or inside MPEG-TS."""

    kind: Literal["klv_udp"] = Field(title="KLV over UDP")
    host: str = Field(default="0.0.0.0", title="Address to listen on")
    port: Port = Field(title="UDP port to listen on")
    container: Literal["klv", "mpegts"] = Field(default="mpegts", title="Raw KLV or MPEG-TS datagrams")


class SrtTelemetry(_Strict):
    """A DJI .SRT subtitle file."""

    kind: Literal["srt"] = Field(title="DJI SRT file")
    path: Path = Field(title="SRT file (relative to the assets file)")
    utc_offset_h: float = Field(default=0.0, ge=-14, le=14, title="Time zone of the drone's clock (h)")
    start_time: AwareDatetime | None = Field(default=None, title="Anchor for SRT files without a clock")
    time_offset_s: float = _time_offset()


class StreamKlvTelemetry(_Strict):
    """The MISB ST 0601 KLV inside the asset's own MPEG-TS video (a camera with an ``mpegts_udp`` source)."""

    kind: Literal["stream_klv"] = Field(title="KLV in the video's transport stream")


class MqttTelemetry(_Strict):
    """The platform's JSON telemetry, published by the asset itself on its telemetry topic."""

    kind: Literal["mqtt"] = Field(title="JSON telemetry over MQTT")


class FixedPosition(_Strict):
    """Where a fixed camera stands."""

    lat: float = Field(ge=-90, le=90, title="Latitude (deg, WGS84)")
    lon: float = Field(ge=-180, le=180, title="Longitude (deg, WGS84)")
    alt_m: float = Field(ge=-1000, le=100_000, title="Altitude (m)")
    alt_ref: AltitudeReference = Field(default=AltitudeReference.ELLIPSOID, title="Altitude reference")


class FixedAngles(_Strict):
    """Yaw (from true north), pitch and roll of a fixed mount (deg)."""

    yaw_deg: float = Field(default=0.0, ge=-360, le=360, title="Yaw from true north (deg)")
    pitch_deg: float = Field(default=0.0, ge=-90, le=90, title="Pitch, up positive (deg)")
    roll_deg: float = Field(default=0.0, ge=-180, le=180, title="Roll (deg)")


class FixedTelemetry(_Strict):
    """A fixed pose: a camera on a mast (surveyed position, mount attitude, camera angles)."""

    kind: Literal["fixed"] = Field(title="Fixed pose")
    position: FixedPosition = Field(title="Camera position")
    platform: FixedAngles = Field(default_factory=FixedAngles, title="Mount attitude")
    gimbal: FixedAngles | None = Field(default=None, title="Camera angles relative to the mount (None: along it)")
    gimbal_frame: AngleFrame = Field(default=AngleFrame.PLATFORM, title="Frame of the gimbal angles")
    publish_every_s: float = Field(default=5.0, gt=0, le=3600, title="Publish the pose as telemetry this often (s)")


TelemetrySourceConfig = Annotated[
    MavlinkUdpTelemetry
    | TlogTelemetry
    | KlvFileTelemetry
    | DataFlashTelemetry
    | UlogTelemetry
    | KlvUdpTelemetry
    | SrtTelemetry
    | StreamKlvTelemetry
    | MqttTelemetry
    | FixedTelemetry,
    Field(discriminator="kind"),
]
FileTelemetryConfig = TlogTelemetry | KlvFileTelemetry | DataFlashTelemetry | UlogTelemetry | SrtTelemetry
FILE_TELEMETRY = (TlogTelemetry, KlvFileTelemetry, DataFlashTelemetry, UlogTelemetry, SrtTelemetry)


# --- cameras --------------------------------------------------------------------------------------


class ZoomConfig(_Strict):
    """How zoom commands are carried out."""

    mode: Literal["digital", "mavlink"] = Field(
        default="digital", title="digital: crop and scale here; mavlink: optical, MAV_CMD_SET_CAMERA_ZOOM"
    )
    max_zoom: float = Field(default=8.0, ge=1, le=200, title="Largest zoom factor accepted")
    target_component: int = Field(default=100, ge=0, le=255, title="MAVLink camera component (mavlink mode)")


class GimbalControl(_Strict):
    """A gimbal the platform can point, through the asset's autopilot."""

    mode: Literal["roi", "pitchyaw"] = Field(
        default="pitchyaw",
        title="roi: MAV_CMD_DO_SET_ROI_LOCATION (the autopilot keeps it); pitchyaw: GIMBAL_MANAGER_SET_PITCHYAW",
    )
    gimbal_device_id: int = Field(default=0, ge=0, le=255, title="MAVLink gimbal device id (0: all)")
    pitch_min_deg: float = Field(default=-90.0, ge=-180, le=0, title="Lowest pitch the gimbal reaches (deg)")
    pitch_max_deg: float = Field(default=30.0, ge=0, le=180, title="Highest pitch the gimbal reaches (deg)")


class LiveConfig(_Strict):
    """Live video for the workstation (WHEP)."""

    enabled: bool = Field(default=True, title="Serve a WHEP endpoint for this camera")
    codec: Literal["h264", "vp8"] = Field(default="h264", title="Video codec (encoded once for every viewer)")
    fps: float = Field(default=30.0, gt=0, le=60, title="Most frames per second encoded")
    bitrate_kbps: int = Field(default=2500, ge=100, le=50_000, title="Target bit rate (kbit/s)")
    keyframe_interval_s: float = Field(default=2.0, gt=0, le=60, title="Keyframe at least this often (s)")
    max_viewers: int = Field(default=16, ge=1, le=256, title="Most viewers at once")


class RecordingConfig(_Strict):
    """Recording of a camera whose source is H.264 (``mpegts_udp``), where ingest has a recordings folder."""

    enabled: bool = Field(default=True, title="Record this camera (where ingest has a recordings folder)")
    segment_s: float = Field(default=10.0, ge=1, le=600, title="Cut a segment at the first keyframe past this (s)")
    keep_days: float = Field(default=7.0, gt=0, le=3650, title="Keep segments this long (days)")
    event_keep_days: float = Field(
        default=30.0, gt=0, le=3650, title="Keep segments an object event overlaps this long (days)"
    )
    event_margin_s: float = Field(
        default=30.0, ge=0, le=3600, title="Hold this long before an event's first and after its last sighting (s)"
    )
    disk_share: float = Field(default=0.2, gt=0, le=1, title="Most of the disk this camera's segments may take")
    min_free_share: float = Field(
        default=0.05, ge=0, lt=1, title="Stop recording (disk low) while the disk's free share is below this"
    )
    queue_units: int = Field(
        default=1000, ge=10, le=100_000, title="Units waiting for the disk before recording drops (a slow disk)"
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.event_keep_days < self.keep_days:
            raise ValueError("event_keep_days must be >= keep_days")
        return self


class CameraConfig(_Strict):
    """One camera of an asset."""

    name: Name = Field(title="Camera name (a topic level)")
    modality: Literal["rgb", "thermal"] = Field(default="rgb", title="rgb or thermal (thermal frames are grey)")
    source: VideoSource = Field(title="Where the video comes from")
    calibration: Path | None = Field(default=None, title="Calibration file (JSON, shared.geometry) at zoom 1")
    hfov_deg: float | None = Field(default=None, gt=0, lt=180, title="Horizontal FOV at zoom 1 without calibration")
    analysis_rate_hz: float = Field(default=5.0, gt=0, le=60, title="Analysis frames published per second")
    analysis_width: int | None = Field(default=None, ge=64, le=16384, title="Scale analysis frames to this width")
    jpeg_quality: int = Field(default=85, ge=10, le=100, title="JPEG quality of analysis frames")
    queue_frames: int = Field(default=2, ge=1, le=64, title="Frames waiting to be published before drops")
    stall_timeout_s: float = Field(default=5.0, gt=0, le=600, title="No frame for this long: the stream stalled")
    retry_min_s: float = Field(default=1.0, gt=0, le=600, title="First retry delay (s)")
    retry_max_s: float = Field(default=30.0, gt=0, le=3600, title="Longest retry delay (s)")
    give_up_after: int | None = Field(default=None, ge=1, title="Failed attempts in a row before FAILED (None: never)")
    zoom: ZoomConfig = Field(default_factory=ZoomConfig, title="Zoom")
    gimbal: GimbalControl | None = Field(default=None, title="Controllable gimbal (None: cannot be pointed)")
    live: LiveConfig = Field(default_factory=LiveConfig, title="Live video")
    recording: RecordingConfig = Field(default_factory=RecordingConfig, title="Recording")

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.retry_max_s < self.retry_min_s:
            raise ValueError("retry_max_s must be >= retry_min_s")
        if self.calibration is not None and self.hfov_deg is not None:
            raise ValueError("give calibration or hfov_deg, not both")
        return self


class Autopilot(_Strict):
    """Where MAVLink commands to the asset's autopilot are sent (UDP)."""

    host: str = Field(title="Autopilot address")
    port: Port = Field(title="Autopilot UDP port")
    system_id: int = Field(default=1, ge=1, le=255, title="Target MAVLink system")
    component_id: int = Field(default=1, ge=0, le=255, title="Target component (gimbal manager)")


class Ground(_Strict):
    """What ingest needs to know about heights around an asset to point its camera."""

    height_m: float = Field(default=0.0, ge=-1000, le=10000, title="Ground height above the ellipsoid (m)")
    geoid_undulation_m: float = Field(default=0.0, ge=-120, le=120, title="Ellipsoid height of mean sea level (m)")


class AssetConfig(_Strict):
    """One asset: a UAV, a fixed camera, a USV."""

    name: Name = Field(title="Asset name (a topic level)")
    kind: AssetKind = Field(title="Asset kind")
    telemetry: TelemetrySourceConfig | None = Field(default=None, title="Telemetry source (None: no pose)")
    cameras: list[CameraConfig] = Field(min_length=1, max_length=32, title="Cameras")
    autopilot: Autopilot | None = Field(default=None, title="Autopilot for MAVLink commands")
    commands: Literal["ingest", "asset"] = Field(
        default="ingest",
        title="Who answers zoom and point commands: ingest (digital zoom, MAVLink to the autopilot), or the asset "
        "itself on the bus (the simulator)",
    )
    ground: Ground = Field(default_factory=Ground, title="Ground and geoid heights")
    pose_max_gap_s: float = Field(default=2.0, gt=0, le=600, title="Interpolate between samples at most this far apart")
    pose_max_extrapolation_s: float = Field(default=0.5, ge=0, le=60, title="Extrapolate at most this far (s)")
    pose_max_age_s: float = Field(default=10.0, gt=0, le=3600, title="Older than this the pose is missing (s)")
    pose_wait_s: float = Field(
        default=0.25, ge=0, le=5, title="Hold a live frame this long after capture for telemetry past it (s)"
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        names = [c.name for c in self.cameras]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"camera names must be unique; repeated: {', '.join(duplicates)}")
        sims = [isinstance(c.source, SimSource) for c in self.cameras]
        if any(sims) and not all(sims):
            raise ValueError("a simulated asset has only sim cameras (the simulator owns the asset)")
        if all(sims) and self.telemetry is not None:
            raise ValueError("a simulated asset publishes its own telemetry; remove telemetry")
        if isinstance(self.telemetry, StreamKlvTelemetry) and not any(
            isinstance(c.source, MpegTsUdpSource) for c in self.cameras
        ):
            raise ValueError("telemetry stream_klv reads the KLV of an mpegts_udp camera; this asset has none")
        needs_autopilot = [c.name for c in self.cameras if c.gimbal is not None or c.zoom.mode == "mavlink"]
        if needs_autopilot and self.autopilot is None:
            raise ValueError(f"cameras {', '.join(needs_autopilot)} send MAVLink commands: give autopilot")
        if self.pose_max_age_s < self.pose_max_extrapolation_s:
            raise ValueError("pose_max_age_s must be >= pose_max_extrapolation_s")
        return self

    @property
    def simulated(self) -> bool:
        """Whether the simulator owns this asset (ingest only relays its live video)."""
        return all(isinstance(c.source, SimSource) for c in self.cameras)


class AssetsFile(_Strict):
    """The whole asset configuration file."""

    version: Literal[1] = Field(default=1, title="File format version")
    assets: list[AssetConfig] = Field(min_length=1, max_length=256, title="Assets")

    @model_validator(mode="after")
    def _check(self) -> Self:
        names = [a.name for a in self.assets]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"asset names must be unique; repeated: {', '.join(duplicates)}")
        ports: dict[int, str] = {}
        for asset, port in udp_ports(self.assets):
            other = ports.setdefault(port, asset)
            if other != asset:
                raise ValueError(f"{other} and {asset} both listen on UDP port {port}")
        return self


def udp_ports(assets: list[AssetConfig]) -> list[tuple[str, int]]:
    """Every UDP port the assets listen on, with who listens (``asset`` or ``asset/camera``)."""
    found: list[tuple[str, int]] = []
    for asset in assets:
        if isinstance(asset.telemetry, MavlinkUdpTelemetry | KlvUdpTelemetry):
            found.append((asset.name, asset.telemetry.port))
        found += [
            (f"{asset.name}/{c.name}", c.source.port) for c in asset.cameras if isinstance(c.source, MpegTsUdpSource)
        ]
    return found
