"""Telemetry sources of an asset, parsed from real bytes by ``shared.protocols``, into its pose buffer.

Live sources (MAVLink or KLV over UDP) publish each sample on the asset's telemetry topic as it arrives;
file sources (tlog, DataFlash, ULog, KLV/MPEG-TS, DJI SRT) are read whole at start and replayed onto the
topic as the video's capture time passes their samples; a fixed pose is published every few seconds; MQTT
telemetry comes from the asset itself and is only read.
"""

from __future__ import annotations

import logging
import socket
import threading
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import (
    FileTelemetryConfig,
    FixedTelemetry,
    KlvUdpTelemetry,
    MavlinkUdpTelemetry,
    SrtTelemetry,
)
from shared.contracts.common import Attitude, GeoPosition, GimbalAttitude, Pose
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols import TelemetryFormat, read_telemetry_file
from shared.protocols.errors import Problem
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import KlvTelemetryDecoder
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mpegts import TsKlvDemuxer
from shared.protocols.sample import sample_id

logger = logging.getLogger(__name__)

PublishSample = Callable[[Telemetry], None]
MAX_DATAGRAM = 65_535


class _ProblemLog:
    """Logs the problems a decoder collects, each once."""

    def __init__(self, asset: str) -> None:
        self.asset = asset
        self._seen = 0

    def report(self, problems: list[Problem]) -> None:
        for problem in problems[self._seen :]:
            logger.warning("%s telemetry: %s", self.asset, problem)
        self._seen = len(problems)


class UdpTelemetry:
    """MAVLink or KLV datagrams on a UDP port, decoded into samples on a thread of their own."""

    def __init__(
        self, asset: str, cfg: MavlinkUdpTelemetry | KlvUdpTelemetry, poses: PoseBuffer, publish: PublishSample
    ) -> None:
        self.asset = asset
        self.cfg = cfg
        self.poses = poses
        self.publish = publish
        self.datagrams = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((cfg.host, cfg.port))
        self.sock.settimeout(0.5)
        self.port = int(self.sock.getsockname()[1])
        self._problems = _ProblemLog(asset)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"telemetry-{asset}", daemon=True)
        self._decode = self._decoder()

    def _decoder(self) -> Callable[[bytes], list[Telemetry]]:
        cfg = self.cfg
        if isinstance(cfg, MavlinkUdpTelemetry):
            mav = MavlinkTelemetryDecoder(self.asset, system_id=cfg.system_id)

            def mavlink(data: bytes) -> list[Telemetry]:
                out = mav.feed_datagram(data, datetime.now(UTC))
                self._problems.report(mav.problems)
                return out

            return mavlink
        klv = KlvTelemetryDecoder(self.asset)
        reader = KlvStreamReader()
        if cfg.container == "klv":

            def raw(data: bytes) -> list[Telemetry]:
                out = [s for off, ls in reader.feed(data) if (s := klv.push(ls, offset=off)) is not None]
                self._problems.report(reader.problems + klv.problems)
                return out

            return raw
        demuxer = TsKlvDemuxer()

        def mpegts(data: bytes) -> list[Telemetry]:
            out: list[Telemetry] = []
            for unit in demuxer.feed(data):
                out += [s for off, ls in reader.feed(unit.data) if (s := klv.push(ls, offset=off)) is not None]
            self._problems.report(demuxer.problems + reader.problems + klv.problems)
            return out

        return mpegts

    def start(self) -> None:
        """Start receiving."""
        self._thread.start()
        logger.info("%s: %s telemetry on UDP %s:%d", self.asset, self.cfg.kind, self.cfg.host, self.port)

    def stop(self) -> None:
        """Stop receiving and close the socket."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self.sock.close()

    def sendto(self, data: bytes, address: tuple[str, int]) -> None:
        """Send from the telemetry port, so that the vehicle's answers come back to it."""
        self.sock.sendto(data, address)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, _ = self.sock.recvfrom(MAX_DATAGRAM)
            except TimeoutError:
                continue
            except OSError:
                if not self._stop.is_set():
                    logger.exception("%s: telemetry socket failed", self.asset)
                return
            self.datagrams += 1
            try:
                samples = self._decode(data)
            except Exception:  # a decoder bug on odd bytes must not stop the telemetry
                logger.exception("%s: could not decode a telemetry datagram", self.asset)
                continue
            for sample in samples:
                self.poses.add(sample)
                self.publish(sample)


FILE_FORMATS: dict[str, TelemetryFormat | None] = {
    "tlog": "tlog",
    "dataflash": "dataflash",
    "ulog": "ulog",
    "srt": "srt",
    "klv_file": None,  # raw KLV or MPEG-TS: told apart by the bytes
}


def shifted(sample: Telemetry, shift: timedelta) -> Telemetry:
    """The sample moved in time by ``shift``, with the id of what it now is."""
    t = sample.sample_time + shift
    return sample.model_copy(update={"sample_time": t, "id": sample_id(sample.asset, sample.source, t)})


class FileTelemetry:
    """A telemetry file read whole, replayed onto the bus as capture time passes its samples.

    ``read`` parses it (moved by the file's ``time_offset_s``), ``shift`` moves it again (a recording re-timed
    to the wall clock), ``load`` puts it into the pose buffer (reading it first if not yet read).
    """

    def __init__(self, asset: str, cfg: FileTelemetryConfig, path: Path, poses: PoseBuffer) -> None:
        self.asset = asset
        self.cfg = cfg
        self.path = path
        self.poses = poses
        self.samples: list[Telemetry] = []
        self.problems: list[Problem] = []
        self._read = False
        self.published = 0
        self._next = 0
        self._lock = threading.Lock()

    def read(self) -> None:
        """Parse the file (problems are logged; readable samples kept)."""
        cfg = self.cfg
        zone, anchor = timedelta(0), None
        if isinstance(cfg, SrtTelemetry):
            zone, anchor = timedelta(hours=cfg.utc_offset_h), cfg.start_time
        samples, problems = read_telemetry_file(
            self.path, asset=self.asset, fmt=FILE_FORMATS[cfg.kind], utc_offset=zone, start_time=anchor
        )
        samples.sort(key=lambda s: s.sample_time)
        self.samples = samples
        self.problems = problems
        self._read = True
        self.shift(timedelta(seconds=cfg.time_offset_s))
        for problem in problems:
            logger.warning("%s: %s: %s", self.asset, self.path.name, problem)
        logger.info("%s: %d telemetry samples from %s", self.asset, len(self.samples), self.path.name)

    def shift(self, shift: timedelta) -> None:
        """Move every sample by ``shift`` (before :meth:`load`)."""
        if shift:
            self.samples = [shifted(s, shift) for s in self.samples]

    def load(self) -> None:
        """Read the file if not yet read, and put its samples into the pose buffer."""
        if not self._read:
            self.read()
        self.poses.extend(self.samples)

    def replay_until(self, t: datetime, publish: PublishSample, limit: int = 50) -> int:
        """Publish the samples up to ``t`` not yet published (at most ``limit``); returns how many.

        Playback that starts again (a looping recording) starts the replay again.
        """
        with self._lock:
            if self._next and self.samples[self._next - 1].sample_time > t:
                self._next = 0
            due: list[Telemetry] = []
            while self._next < len(self.samples) and self.samples[self._next].sample_time <= t:
                due.append(self.samples[self._next])
                self._next += 1
        for sample in due[-limit:]:
            publish(sample)
        self.published += min(len(due), limit)
        return len(due)


def fixed_pose(cfg: FixedTelemetry) -> Pose:
    """The pose of a fixed camera."""
    p, m = cfg.position, cfg.platform
    gimbal = None
    if cfg.gimbal is not None:
        gimbal = GimbalAttitude(
            yaw_deg=cfg.gimbal.yaw_deg,
            pitch_deg=cfg.gimbal.pitch_deg,
            roll_deg=cfg.gimbal.roll_deg,
            frame=cfg.gimbal_frame,
        )
    return Pose(
        position=GeoPosition(lat=p.lat, lon=p.lon, alt_m=p.alt_m, alt_ref=p.alt_ref),
        platform=Attitude(yaw_deg=m.yaw_deg, pitch_deg=m.pitch_deg, roll_deg=m.roll_deg),
        gimbal=gimbal,
    )


def fixed_sample(asset: str, pose: Pose, at: datetime) -> Telemetry:
    """The fixed pose as a telemetry sample at ``at``."""
    return Telemetry(
        id=sample_id(asset, TelemetrySource.FIXED, at),
        asset=asset,
        sample_time=at,
        source=TelemetrySource.FIXED,
        position=pose.position,
        platform=pose.platform,
        gimbal=pose.gimbal,
    )
