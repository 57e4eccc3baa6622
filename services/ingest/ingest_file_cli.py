"""``inus ingest-file VIDEO [TELEMETRY]``: a recorded flight through ingest as if it were live.

The video and its telemetry file (tlog, DataFlash .BIN, ULog, DJI SRT, KLV; none: the KLV inside the video's
own transport stream) become one asset with one camera of the ingest service, read by its own file
sources, aligned frame by frame by its pose buffer and published on the bus like any live asset: analysis
frames with their pose, the telemetry as the video passes it, the asset's status. Detection, tracking,
localization and the back end take it from there.

Timeline: ``wall`` (default) re-times the flight to now, played in real time, so the platform sees it as a
live flight; ``recorded`` keeps the flight's own UTC times, played at ``--rate`` (or ``--fast``: as fast as
decoded). Exit status: 0 when the video played to its end, 1 when it could not be played (unreadable video,
no broker), 2 for bad arguments or an unusable telemetry file. The broker: ``MQTT_URL`` and ``INUS_MQTT_*``.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import get_args

from pydantic import ValidationError

from services.ingest.assets import AssetConfig, AssetsFile, CameraConfig, FileSource, LiveConfig
from services.ingest.assets_loader import LoadedAssets
from services.ingest.config import IngestSettings
from services.ingest.recording import Recording, RecordingError, place, telemetry_source
from services.ingest.service import IngestService
from shared.bus import BusSettings
from shared.contracts.assets import AssetKind, StreamState
from shared.geometry.camera import load_calibration
from shared.protocols import TelemetryFormat
from shared.runtime import stop_on_signals

logger = logging.getLogger(__name__)

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
POLL_S = 0.2
CONNECT_S = 10.0
DRAIN_S = 5.0
"""After the last frame, wait this long at most for the frames in hand to be published."""


def _time(text: str) -> datetime:
    value = datetime.fromisoformat(text)
    if value.tzinfo is None:
        raise argparse.ArgumentTypeError("give the time zone, e.g. 2024-05-01T10:00:00+00:00")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Arguments of ``inus ingest-file``."""
    parser = argparse.ArgumentParser(prog="inus ingest-file", description=__doc__.splitlines()[0])
    parser.add_argument("video", type=Path, help="recorded video (any container FFmpeg reads)")
    parser.add_argument("telemetry", type=Path, nargs="?", help="telemetry file (default: the KLV in the video)")
    parser.add_argument("--asset", help="asset name (default: from the video's file name)")
    parser.add_argument("--camera", default="rgb", help="camera name (rgb)")
    parser.add_argument("--kind", choices=[k.value for k in AssetKind], default="uav", help="asset kind (uav)")
    parser.add_argument("--format", choices=get_args(TelemetryFormat), help="telemetry format (default: detected)")
    parser.add_argument("--utc-offset", type=float, default=0.0, help="time zone of DJI SRT clocks (hours)")
    parser.add_argument("--video-start", type=_time, help="UTC time of the first frame (default: from the files)")
    parser.add_argument("--offset", type=float, default=0.0, help="the video starts this much later (s)")
    parser.add_argument("--timeline", choices=("wall", "recorded"), default="wall", help="re-time to now (wall)")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed on the recorded timeline (1)")
    parser.add_argument("--fast", action="store_true", help="recorded timeline as fast as decoded")
    lens = parser.add_mutually_exclusive_group()
    lens.add_argument("--hfov", type=float, help="horizontal field of view at zoom 1 (deg)")
    lens.add_argument("--calibration", type=Path, help="camera calibration file (inus calibrate)")
    parser.add_argument("--analysis-rate", type=float, default=5.0, help="analysis frames per second (5)")
    parser.add_argument("--live", action="store_true", help="serve the video over WHEP too")
    return parser


def asset_name(video: Path) -> str:
    """An asset name from a file name (letters, digits, ``-`` and ``_``; at most 64)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", video.stem).strip("-")[:64] or "recording"


def assets_for(args: argparse.Namespace, recording: Recording) -> AssetsFile:
    """The one-asset configuration that plays the recording; raises ValidationError."""
    wall = args.timeline == "wall"
    source = FileSource(
        kind="file",
        path=recording.video.resolve(),
        realtime=wall or not args.fast,
        rate=1.0 if wall else args.rate,
        start_time=recording.video_start,
        timeline=args.timeline,
    )
    telemetry = telemetry_source(
        recording.telemetry.resolve(),
        recording.format,
        utc_offset_h=args.utc_offset,
        start_time=recording.video_start if args.video_start is not None else None,  # cue time 0 of untimed SRT
    )
    camera = CameraConfig(
        name=args.camera,
        source=source,
        calibration=args.calibration.resolve() if args.calibration else None,
        hfov_deg=args.hfov,
        analysis_rate_hz=args.analysis_rate,
        give_up_after=3,
        retry_min_s=0.5,
        retry_max_s=2.0,
        live=LiveConfig(enabled=args.live),
    )
    asset = AssetConfig(
        name=args.asset or asset_name(recording.video),
        kind=AssetKind(args.kind),
        telemetry=telemetry,
        cameras=[camera],
        pose_wait_s=0.0,  # the whole file is in the pose buffer before the first frame
    )
    return AssetsFile(assets=[asset])


def _loaded(config: AssetsFile, calibration: Path | None) -> LoadedAssets:
    asset = config.assets[0]
    calibrations = {}
    if calibration is not None:
        calibrations[(asset.name, asset.cameras[0].name)] = load_calibration(calibration)
    return LoadedAssets(path=Path.cwd() / "ingest-file", config=config, calibrations=calibrations)


def _drained(service: IngestService) -> bool:
    pipelines = [p for rt in service.assets.values() for p in rt.pipelines]
    return all(p.publisher is None or (len(p.publisher.queue) == 0 and len(p.publisher.window) == 0) for p in pipelines)


def play(service: IngestService, stop: threading.Event) -> int:
    """Start the service, wait for the video's end (or ``stop``), let the last frames go out, stop it."""
    service.start(connect_timeout_s=CONNECT_S)
    try:
        if not service.wait_connected(0.0):
            print("inus ingest-file: the broker is not reachable (MQTT_URL, INUS_MQTT_*)", file=sys.stderr)
            return EXIT_FAILED
        pipeline = next(p for rt in service.assets.values() for p in rt.pipelines)
        while not stop.wait(POLL_S) and pipeline.status().state is not StreamState.FAILED:
            pass
        deadline = time.monotonic() + DRAIN_S
        while not _drained(service) and time.monotonic() < deadline:
            time.sleep(POLL_S)
        status = pipeline.status()
        files = next(rt.files for rt in service.assets.values())
        published = pipeline.publisher.stats.published if pipeline.publisher is not None else 0
        print(
            f"inus ingest-file: {status.frames} frames read, {published} analysis frames and "
            f"{files.published if files is not None else 0} telemetry samples published"
            + (f"; {status.detail}" if status.detail else ""),
            file=sys.stderr,
        )
        return EXIT_OK if status.frames > 0 else EXIT_FAILED
    finally:
        service.stop()


def run(argv: list[str] | None, bus_settings: BusSettings | None = None, stop: threading.Event | None = None) -> int:
    """Parse the arguments, place the recording in time, and play it; returns the exit status."""
    args = build_parser().parse_args(argv)
    if args.rate <= 0 or (args.timeline == "wall" and (args.rate != 1.0 or args.fast)):
        print("inus ingest-file: --rate (> 0) and --fast need --timeline recorded", file=sys.stderr)
        return EXIT_USAGE
    if not args.video.is_file():
        print(f"inus ingest-file: no such video file: {args.video}", file=sys.stderr)
        return EXIT_USAGE
    try:
        recording = place(
            args.video,
            args.telemetry or args.video,
            fmt=args.format,
            video_start=args.video_start,
            offset_s=args.offset,
            utc_offset_h=args.utc_offset,
        )
        loaded = _loaded(assets_for(args, recording), args.calibration)
        settings = IngestSettings(instance=f"file-{loaded.config.assets[0].name}", whep_port=0)
        bus = bus_settings or BusSettings()
    except RecordingError as exc:
        if args.telemetry is None:
            exc = RecordingError(f"{args.video}: no KLV telemetry inside; give the video's telemetry file ({exc})")
        print(f"inus ingest-file: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (ValidationError, ValueError, OSError) as exc:
        print(f"inus ingest-file: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(
        f"inus ingest-file: {recording.video.name} starts at {recording.video_start.isoformat()} "
        f"({recording.start_from}); {recording.format} telemetry from {recording.telemetry.name}",
        file=sys.stderr,
    )
    service = IngestService(settings, bus, loaded)
    return play(service, stop or stop_on_signals(logger))


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``inus ingest-file``."""
    return run(argv)


if __name__ == "__main__":
    sys.exit(main())
