"""Small real media for the ingest tests: a video written by OpenCV, image folders, telemetry as tlog bytes."""

from __future__ import annotations

import math
from datetime import UTC, datetime, timedelta
from pathlib import Path

import cv2
import numpy as np

from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPosition,
    GimbalAttitude,
    VelocityNED,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import TlogWriter
from shared.protocols.sample import to_unix_us

T0 = datetime(2024, 5, 1, 10, 0, 0, tzinfo=UTC)
LAT0, LON0, ALT0 = 38.1030, 23.7830, 370.0


def frame_image(index: int, width: int = 320, height: int = 240) -> np.ndarray:
    """A frame whose content tells its index: a white bar at column 10 * index, and noise-free grey."""
    image = np.full((height, width, 3), 60, np.uint8)
    x = (10 * index) % (width - 10)
    image[:, x : x + 10] = 255
    cv2.putText(image, str(index), (20, height // 2), cv2.FONT_HERSHEY_SIMPLEX, 1.5, (0, 200, 255), 3)
    return image


def write_video(path: Path, frames: int, fps: float = 10.0, size: tuple[int, int] = (320, 240)) -> Path:
    """An MPEG-4 Part 2 file written by OpenCV's VideoWriter."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, size)
    assert writer.isOpened(), "OpenCV cannot write mp4v here"
    for i in range(frames):
        writer.write(frame_image(i, *size))
    writer.release()
    return path


def write_images(folder: Path, count: int, size: tuple[int, int] = (320, 240)) -> Path:
    """PNG files named so that sorted order is frame order (written out of order on purpose)."""
    folder.mkdir(parents=True, exist_ok=True)
    for i in reversed(range(count)):
        cv2.imwrite(str(folder / f"frame_{i:04d}.png"), frame_image(i, *size))
    return folder


def flight(
    asset: str,
    seconds: float,
    rate_hz: float = 10.0,
    *,
    yaw0: float = 170.0,
    yaw_rate: float = 4.0,
    start: datetime = T0,
) -> list[Telemetry]:
    """A UAV flying north at 10 m/s, turning at ``yaw_rate`` deg/s (across 180 deg), gimbal pitched down."""
    out = []
    for k in range(int(seconds * rate_hz) + 1):
        t = k / rate_hz
        yaw = (yaw0 + yaw_rate * t) % 360.0
        out.append(
            Telemetry(
                asset=asset,
                sample_time=start + timedelta(seconds=t),
                source=TelemetrySource.MAVLINK,
                position=GeoPosition(
                    lat=LAT0 + 10.0 * t / 111_000.0, lon=LON0, alt_m=ALT0 + t, alt_ref=AltitudeReference.MSL
                ),
                platform=Attitude(yaw_deg=yaw, pitch_deg=2.0, roll_deg=-1.0),
                gimbal=GimbalAttitude(yaw_deg=yaw, pitch_deg=-45.0, roll_deg=0.0, frame=AngleFrame.EARTH),
                camera=CameraState(zoom=1.0, hfov_deg=60.0, vfov_deg=46.8),
                velocity=VelocityNED(north=10.0, east=0.0, down=-1.0),
            )
        )
    return out


def write_tlog(path: Path, samples: list[Telemetry]) -> Path:
    """The samples as a vehicle would send them, recorded in a .tlog (record time = sample time)."""
    encoder = MavlinkEncoder(system_id=1)
    t0_us = to_unix_us(samples[0].sample_time)
    with path.open("wb") as handle:
        writer = TlogWriter(handle)
        writer.write(encoder.system_time(0, time_unix_us=t0_us), t0_us)
        for sample in samples:
            us = to_unix_us(sample.sample_time)
            boot_ms = (us - t0_us) // 1000
            for frame in encoder.telemetry_frames(sample, boot_ms):
                writer.write(frame, us)
    return path


def yaw_error(a: float, b: float) -> float:
    """Smallest difference between two headings (deg)."""
    return abs((a - b + 180.0) % 360.0 - 180.0)


def hfov(zoom: float, base_deg: float) -> float:
    """Pinhole field of view narrowed by a zoom factor."""
    return math.degrees(2 * math.atan(math.tan(math.radians(base_deg) / 2) / zoom))
