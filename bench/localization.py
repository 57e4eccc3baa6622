"""Localization benchmark: ground fixes per second for one batch of pixels (flat ground, with and without
error estimates, and on a height grid), the latency of one event through the running service on a real
broker, and the accuracy goals measured on the simulated world through the service's fix-building code.
Rates use the fastest of ``REPEATS`` runs; ``fixes_per_s_median`` shows how much a shared machine slowed
the others.

Run: .venv/bin/python -m bench.localization   (prints one JSON object on its last line)
     .venv/bin/python -m bench.localization --only rates latency sim   (a subset)
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from bench.support.servers import dev_mosquitto
from services.localization.config import (
    AnchorPoint,
    AnchorSettings,
    EllipsoidGround,
    ErrorSigmas,
    GridGround,
    LocalizationSettings,
)
from services.localization.fixes import output_id
from services.localization.service import LocalizationService
from services.sim.world.config import WorldConfig
from services.sim.world.platforms import UavFlightConfig
from services.sim.world.presets import SimCamera, build_rig
from services.sim.world.rig import UAV_RGB, CameraRig, CameraView
from services.sim.world.scene import ActorState, World, WorldState, get_world
from services.sim.world.shapes import actor_boxes, map_to_camera
from services.sim.world.telemetry import TelemetryNoise, TelemetryStream, to_contract
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    BBox,
    CameraState,
    GeoPosition,
    GimbalAttitude,
    ObjectClass,
    Pose,
)
from shared.contracts.common import Attitude as AttitudeModel
from shared.contracts.detections import Detection, Detections
from shared.contracts.frames import FrameRef, PoseQuality
from shared.contracts.localization import LocalizedObject
from shared.geometry.camera import CalibrationFile, Distortion, Intrinsics, save_calibration
from shared.geometry.geodesy import LocalOrigin, geodetic_to_enu, geodetic_to_ned
from shared.geometry.ground import pixels_to_ground
from shared.geometry.projection import CameraPose, world_to_pixel
from shared.geometry.rotation import Attitude
from shared.geometry.surface import EllipsoidHeight, HeightGrid
from shared.geometry.uncertainty import ErrorModel, localize

logger = logging.getLogger(__name__)

BATCH = 100_000
UNCERTAINTY_BATCH = 10_000
REPEATS = 7
LAT0, LON0, H_GROUND = 59.91, 10.75, 40.0
KEYS = (
    "fixes_per_s",
    "fixes_per_s_median",
    "fixes_valid_fraction",
    "fixes_with_uncertainty_per_s",
    "dem_fixes_per_s",
    "event_latency_ms",
    "event_latency_p90_ms",
    "event_latency_max_ms",
    "event_latency_events",
    "sim_round_trip_max_error_m",
    "sim_round_trip_fixes",
    "sim_anchor_centroid_person_median_m",
    "sim_anchor_centroid_person_p90_m",
    "sim_anchor_centroid_vehicle_median_m",
    "sim_anchor_centroid_vehicle_p90_m",
    "sim_anchor_bottom_person_median_m",
    "sim_anchor_bottom_person_p90_m",
    "sim_anchor_bottom_vehicle_median_m",
    "sim_anchor_bottom_vehicle_p90_m",
    "sim_anchor_contact_person_median_m",
    "sim_anchor_contact_person_p90_m",
    "sim_anchor_contact_vehicle_median_m",
    "sim_anchor_contact_vehicle_p90_m",
    "sim_noise_median_error_m",
    "sim_noise_ce90_coverage",
    "sim_noise_mean_ce90_m",
    "sim_noise_fixes",
    "sim_noise_all_median_error_m",
    "sim_noise_all_ce90_coverage",
    "sim_noise_all_fixes",
    "sim_noise_frames",
    *(
        f"{prefix}_{name}"
        for prefix in ("sim_motion", "sim_motion_white")
        for name in (
            "samples",
            "published_share",
            "steady_share",
            *(
                f"{way}_{steady}{what}"
                for way in ("kalman", "differenced")
                for steady in ("", "steady_")
                for what in ("speed_rms_mps", "heading_rms_deg")
            ),
        )
    ),
    "quick",
)
"""The keys of the JSON object this bench prints (all groups)."""


def _scene() -> tuple[CameraPose, Intrinsics, np.ndarray]:
    intr = Intrinsics.from_hfov(1920, 1080, 62.0, Distortion(k1=-0.21, k2=0.06, k3=-0.008, p1=0.0009, p2=-0.0006))
    pose = CameraPose.from_platform(
        LAT0, LON0, H_GROUND + 100.0, Attitude(35.0, 3.0, -4.0), Attitude(10.0, -45.0, 0.0), "heading"
    )
    rng = np.random.default_rng(0)
    pixels = np.column_stack([rng.uniform(0, 1919, BATCH), rng.uniform(0, 1079, BATCH)])
    return pose, intr, pixels


def _hills() -> HeightGrid:
    dlat, dlon = 1e-4, 2e-4
    rows = cols = 200
    lat0, lon0 = LAT0 - rows / 2 * dlat, LON0 - cols / 2 * dlon
    la, lo = np.meshgrid(lat0 + np.arange(rows) * dlat, lon0 + np.arange(cols) * dlon, indexing="ij")
    ned = geodetic_to_ned(la.ravel(), lo.ravel(), np.zeros(la.size), LocalOrigin(LAT0, LON0, 0.0))
    h = H_GROUND + 10.0 * np.sin(ned[:, 1] / 70.0) * np.cos(ned[:, 0] / 55.0)
    return HeightGrid(h.reshape(rows, cols), lat0, lon0, dlat, dlon)


def _timings(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(fastest, median) wall time of ``REPEATS`` calls after a warm-up; the fastest is the least disturbed
    by other work on a shared machine."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def measure_fixes_per_s(repeats: int = REPEATS) -> dict[str, float]:
    """Flat ground (constant ellipsoidal height), distortion on, one pose, a batch of 100,000 pixels."""
    pose, intr, pixels = _scene()
    surface = EllipsoidHeight(H_GROUND)
    fix = pixels_to_ground(pose, intr, pixels, surface)
    fastest, median = _timings(lambda: pixels_to_ground(pose, intr, pixels, surface), repeats)
    return {
        "fixes_per_s": BATCH / fastest,
        "fixes_per_s_median": BATCH / median,
        "fixes_valid_fraction": float(fix.valid.mean()),
    }


def measure_fixes_with_uncertainty_per_s(repeats: int = REPEATS) -> dict[str, float]:
    """Fixes with CE90/LE90 and error ellipse (20 extra ray casts each) on flat ground."""
    pose, intr, pixels = _scene()
    px = pixels[:UNCERTAINTY_BATCH]
    surface = EllipsoidHeight(H_GROUND)
    model = ErrorModel(sigma_time_s=0.02, sigma_surface_m=0.5, velocity_ned_mps=(8.0, 3.0, 0.0))
    fastest, _ = _timings(lambda: localize(pose, intr, px, surface, model), repeats)
    return {"fixes_with_uncertainty_per_s": UNCERTAINTY_BATCH / fastest}


def measure_dem_fixes_per_s(repeats: int = REPEATS) -> dict[str, float]:
    """Height grid (11 m cells, +-10 m hills): march and refine, same batch."""
    pose, intr, pixels = _scene()
    grid = _hills()
    fastest, _ = _timings(lambda: pixels_to_ground(pose, intr, pixels, grid), repeats)
    return {"dem_fixes_per_s": BATCH / fastest}


# --- event latency through the running service ------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
LATENCY_EVENTS = 50
EVENT_TIMEOUT_S = 5.0
SERVICE_START_S = 30.0


def _latency_detections(seq: int) -> Detections:
    """One person seen from 100 m at 45 degrees look-down, pinhole lens from the pose's field of view."""
    pose = Pose(
        position=GeoPosition(lat=LAT0, lon=LON0, alt_m=H_GROUND + 100.0, alt_ref=AltitudeReference.ELLIPSOID),
        platform=AttitudeModel(yaw_deg=35.0, pitch_deg=3.0, roll_deg=-4.0),
        gimbal=GimbalAttitude(yaw_deg=10.0, pitch_deg=-45.0, roll_deg=0.0, frame=AngleFrame.EARTH),
        camera=CameraState(zoom=1.0, hfov_deg=62.0),
    )
    frame = FrameRef(
        asset="uav1",
        camera="rgb",
        seq=seq,
        capture_time=datetime.now(UTC),
        width=1920,
        height=1080,
        pose=pose,
        pose_quality=PoseQuality.INTERPOLATED,
    )
    box = BBox(x1=950.0, y1=520.0, x2=970.0, y2=580.0)
    return Detections(
        frame=frame, detector="bench", detections=[Detection(box=box, label=ObjectClass.PERSON, score=0.9)]
    )


class _Arrivals:
    """LocalizedObject arrival times by message id."""

    def __init__(self) -> None:
        self.times: dict[str, float] = {}
        self._cond = threading.Condition()

    def __call__(self, delivery: Delivery) -> None:
        now = time.perf_counter()
        with self._cond:
            self.times.setdefault(delivery.message.id, now)
            self._cond.notify_all()

    def wait(self, message_id: str, timeout: float) -> float | None:
        with self._cond:
            self._cond.wait_for(lambda: message_id in self.times, timeout)
            return self.times.get(message_id)


@contextmanager
def _running_service(url: str, workdir: Path) -> Iterator[subprocess.Popen[bytes]]:
    """``python -m services.localization`` against the broker at ``url`` (flat ground), stopped afterwards."""
    env = {
        **os.environ,
        "MQTT_URL": url,
        "INUS_LOCALIZATION_INSTANCE": "bench",
        "INUS_LOCALIZATION_GROUND": json.dumps({"kind": "ellipsoid", "height_m": H_GROUND}),
    }
    log = (workdir / "service.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-m", "services.localization"], cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT
    )
    try:
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
        log.close()


def measure_event_latency_ms(n: int = LATENCY_EVENTS) -> dict[str, float]:
    """One Detections published -> its LocalizedObject received, through the service process on Mosquitto.

    The service runs as its own process (``python -m services.localization``) on a fresh broker from
    broker/mosquitto.dev.conf; events are sent one at a time, each after the previous one's answer.
    """
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        with dev_mosquitto(work) as url, _running_service(url, work) as proc:
            arrivals = _Arrivals()
            bus = Bus(BusSettings(url=url), service="bench", instance="latency", persistent=False)
            bus.subscribe(topics.Filters.LOCALIZED, arrivals)
            with bus:
                if not bus.wait_connected(10.0):
                    raise RuntimeError("bench client could not connect to the broker")
                _warm_up(bus, arrivals, proc, work)
                latencies = []
                for i in range(n):
                    message = _latency_detections(i + 1)
                    sent = time.perf_counter()
                    bus.publish(topics.detections("uav1", "rgb"), message)
                    got = arrivals.wait(output_id(message.id, 0), EVENT_TIMEOUT_S)
                    if got is None:
                        raise RuntimeError(f"event {i} got no localized object in {EVENT_TIMEOUT_S} s")
                    latencies.append((got - sent) * 1000.0)
    arr = np.array(latencies)
    return {
        "event_latency_ms": float(np.percentile(arr, 50)),
        "event_latency_p90_ms": float(np.percentile(arr, 90)),
        "event_latency_max_ms": float(arr.max()),
        "event_latency_events": float(n),
    }


def _warm_up(bus: Bus, arrivals: _Arrivals, proc: subprocess.Popen[bytes], work: Path) -> None:
    """Publish until the service answers: it has started, subscribed and loaded its caches."""
    deadline = time.monotonic() + SERVICE_START_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"localization exited: {(work / 'service.log').read_text()[-2000:]}")
        message = _latency_detections(0)
        bus.publish(topics.detections("uav1", "rgb"), message)
        if arrivals.wait(output_id(message.id, 0), 1.0) is not None:
            return
    raise RuntimeError(f"localization did not answer in {SERVICE_START_S} s")


# --- accuracy on the simulated world, through the service's fix building ---------------------------

SIM_ASSET, SIM_CAMERA, SIM_CALIBRATION = "uav1", "rgb", "sim-uav1-rgb"
SIM_EPOCH = datetime(2025, 5, 14, 9, 0, 0, tzinfo=UTC)
SIM_RATE_HZ = 10.0
ROUND_TRIP_PITCHES = (-90.0, -70.0, -45.0, -30.0, -20.0, -10.0)
REALISTIC = TelemetryNoise(gnss_sigma_m=1.0, vertical_factor=1.5, attitude_sigma_deg=0.5, rate_hz=SIM_RATE_HZ)
"""GNSS 1 m per horizontal axis, 1.5 m vertical, attitude 0.5 deg on each platform axis (white, per sample).
The simulator adds half the attitude sigma to the gimbal pitch encoder."""
REALISTIC_ERRORS = ErrorSigmas(
    gnss_horizontal_m=1.0,
    gnss_vertical_m=1.5,
    attitude_tilt_deg=math.hypot(0.5, 0.25),
    attitude_heading_deg=0.5,
    timing_s=0.0,
    pixel_px=1.0,
)
"""What the service is told about that source: the level error about the camera's lateral axis is the
platform's 0.5 deg and the gimbal encoder's 0.25 deg together (applied to both level axes, conservatively)."""
WANDERING_JITTER = ErrorSigmas(
    gnss_horizontal_m=0.1,
    gnss_vertical_m=0.15,
    attitude_tilt_deg=math.hypot(0.05, 0.025),
    attitude_heading_deg=0.05,
    timing_s=0.0,
    pixel_px=1.0,
)
"""The white part of that source, as the service is told it (the box jitter is white)."""
WANDERING = TelemetryNoise(
    gnss_sigma_m=0.1,
    gnss_bias_m=1.5,
    vertical_factor=1.5,
    attitude_sigma_deg=0.05,
    attitude_bias_deg=0.5,
    rate_hz=SIM_RATE_HZ,
)
"""GNSS and attitude errors as real receivers and AHRS make them: slowly wandering biases (periods 40-400 s,
about 1 m and 0.35 deg RMS) plus small white noise."""
BOX_SIGMA_PX = 1.0
"""Detector jitter added to every box edge (px, 1 sigma) in the noisy runs."""
MOTION_SETTLE_S = 5.0
MIN_VEHICLE_SPEED_MPS = 3.0
BOX_MARGIN_PX = 2.0


@dataclass
class _Sim:
    """One simulated camera, its telemetry and a localization service configured for it."""

    world: World
    rig: CameraRig
    stream: TelemetryStream
    service: LocalizationService
    box_rng: np.random.Generator
    box_sigma_px: float

    def view(self, k: int) -> tuple[CameraView, FrameRef, WorldState]:
        """True view, the frame reference with the reported pose, and the world, at frame ``k``."""
        t = k / SIM_RATE_HZ
        view = self.rig.view_at(t)
        tel = to_contract(self.stream.sample(k), SIM_ASSET, SIM_EPOCH)
        pose = Pose(
            position=tel.position, platform=tel.platform, gimbal=tel.gimbal, camera=tel.camera, velocity=tel.velocity
        )
        k_int = view.intrinsics
        ref = FrameRef(
            asset=SIM_ASSET,
            camera=SIM_CAMERA,
            seq=k,
            capture_time=SIM_EPOCH + timedelta(seconds=t),
            width=k_int.width,
            height=k_int.height,
            pose=pose,
            pose_quality=PoseQuality.INTERPOLATED,
            calibration=SIM_CALIBRATION,
        )
        return view, ref, self.world.state_at(t)

    def object_boxes(self, view: CameraView, state: WorldState) -> list[tuple[ActorState, BBox]]:
        """Every actor wholly in the image with its box (edge coordinates) drawn from its body's 3-D parts."""
        boxes = actor_boxes(self.world, state, night=False)
        cam = map_to_camera(self.world, view.pose, boxes.corners)
        px = view.intrinsics.project_camera(cam.reshape(-1, 3)).reshape(-1, 8, 2)
        k = view.intrinsics
        out = []
        for i, actor in enumerate(state.actors):
            pts = px[boxes.owner == i].reshape(-1, 2)
            if not len(pts) or not np.all(np.isfinite(pts)):
                continue
            (x1, y1), (x2, y2) = pts.min(axis=0) + 0.5, pts.max(axis=0) + 0.5
            if self.box_sigma_px > 0:
                x1, y1, x2, y2 = np.array([x1, y1, x2, y2]) + self.box_rng.normal(0.0, self.box_sigma_px, 4)
            inside = x1 >= BOX_MARGIN_PX and y1 >= BOX_MARGIN_PX and x2 <= k.width - BOX_MARGIN_PX
            if inside and y2 <= k.height - BOX_MARGIN_PX and y2 - y1 >= 4.0 and x2 - x1 >= 2.0:
                out.append((actor, BBox(x1=float(x1), y1=float(y1), x2=float(x2), y2=float(y2))))
        return out


def _sim(
    workdir: Path,
    pitch_deg: float,
    noise: TelemetryNoise,
    errors: ErrorSigmas,
    box_sigma_px: float,
    seed: int,
    jitter: ErrorSigmas | None = None,
) -> _Sim:
    world = get_world(WorldConfig())
    cam = SimCamera(
        asset=SIM_ASSET,
        platform="uav",
        spec=UAV_RGB,
        flight=UavFlightConfig(altitude_m=100.0),
        gimbal_pitch_deg=pitch_deg,
    )
    rig = build_rig(world, cam, seed)
    save_calibration(workdir / f"{SIM_CALIBRATION}.json", CalibrationFile.from_intrinsics(UAV_RGB.intrinsics()))
    if isinstance(world.ground, HeightGrid):
        world.ground.save_npz(workdir / "ground.npz")
        ground: GridGround | EllipsoidGround = GridGround(kind="grid", path=workdir / "ground.npz", sigma_m=0.0)
    else:
        ground = EllipsoidGround(kind="ellipsoid", height_m=world.ground.height, sigma_m=0.0)
    settings = LocalizationSettings(calibrations_dir=workdir, ground=ground, errors=errors)
    if jitter is not None:
        settings = settings.model_copy(update={"jitter": jitter})
    service = LocalizationService(settings, lambda _topic, _message: None, wall=SIM_EPOCH.timestamp)
    return _Sim(world, rig, TelemetryStream(rig, noise, seed), service, np.random.default_rng([seed, 9]), box_sigma_px)


def _horizontal_errors(objects: list[LocalizedObject], truth: list[ActorState]) -> np.ndarray:
    """Horizontal distance (m) of each fix from its actor's true ground position."""
    out = np.empty(len(objects))
    for i, (obj, actor) in enumerate(zip(objects, truth, strict=True)):
        enu = geodetic_to_enu(obj.position.lat, obj.position.lon, actor.h, LocalOrigin(actor.lat, actor.lon, actor.h))
        out[i] = math.hypot(enu[0, 0], enu[0, 1])
    return out


def _sim_frames(n_frames: int, step: int) -> range:
    return range(0, n_frames * step, step)


def measure_sim_round_trip(n_frames: int = 40, step: int = 37) -> dict[str, float]:
    """Noiseless poses, lens distortion on: each actor's true ground-contact pixel, sent as a box centroid,
    must come back on its true position (within 1 cm) at every gimbal pitch down to 10 deg below the horizon."""
    worst = 0.0
    count = 0
    with tempfile.TemporaryDirectory() as tmp:
        for pitch in ROUND_TRIP_PITCHES:
            sim = _sim(Path(tmp), pitch, TelemetryNoise(rate_hz=SIM_RATE_HZ), ErrorSigmas(), 0.0, seed=3)
            for k in _sim_frames(n_frames, step):
                view, ref, state = sim.view(k)
                actors = list(state.actors)
                px, ok = world_to_pixel(
                    view.pose, view.intrinsics, [a.lat for a in actors], [a.lon for a in actors], [a.h for a in actors]
                )
                ok &= view.intrinsics.in_image(px)
                keep = [a for a, good in zip(actors, ok, strict=True) if good]
                boxes = [BBox(x1=u - 4.5, y1=v - 4.5, x2=u + 5.5, y2=v + 5.5) for u, v in px[ok]]
                if not boxes:
                    continue
                message = Detections(
                    frame=ref,
                    detector="truth",
                    detections=[Detection(box=b, label=ObjectClass.UNKNOWN, score=1.0) for b in boxes],
                )
                objects = sim.service.fixes.from_detections(message).objects
                if len(objects) != len(keep):
                    raise RuntimeError(f"pitch {pitch}: {len(keep) - len(objects)} noiseless fixes refused")
                for obj, actor in zip(objects, keep, strict=True):
                    enu = geodetic_to_enu(
                        obj.position.lat,
                        obj.position.lon,
                        obj.position.alt_m,
                        LocalOrigin(actor.lat, actor.lon, actor.h),
                    )
                    worst = max(worst, float(np.linalg.norm(enu[0])))
                count += len(objects)
    return {"sim_round_trip_max_error_m": worst, "sim_round_trip_fixes": float(count)}


def measure_sim_anchor_error(n_frames: int = 60, step: int = 23) -> dict[str, float]:
    """Noiseless poses, boxes drawn around the actors' 3-D bodies: how far each box point lands from the
    footprint centre (median per class), for the centroid, the bottom centre and the contact point."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        sim = _sim(Path(tmp), -45.0, TelemetryNoise(rate_hz=SIM_RATE_HZ), ErrorSigmas(), 0.0, seed=4)
        frames = [sim.view(k) for k in _sim_frames(n_frames, step)]
        found = [(ref, sim.object_boxes(view, state)) for view, ref, state in frames]
        for point in AnchorPoint:
            for label, height in ((ObjectClass.PERSON, 1.75), (ObjectClass.VEHICLE, 1.8)):
                anchors = {label: AnchorSettings(point=point, height_m=height)}
                service = LocalizationService(
                    sim.service.settings.model_copy(update={"anchors": {**sim.service.settings.anchors, **anchors}}),
                    lambda _t, _m: None,
                    wall=SIM_EPOCH.timestamp,
                )
                errors = []
                for ref, items in found:
                    chosen = [(a, b) for a, b in items if _label(a) is label]
                    if not chosen:
                        continue
                    message = Detections(
                        frame=ref,
                        detector="truth",
                        detections=[Detection(box=b, label=label, score=1.0) for _, b in chosen],
                    )
                    objects = service.fixes.from_detections(message).objects
                    errors.append(_horizontal_errors(objects, [a for a, _ in chosen]))
                e = np.concatenate(errors)
                out[f"sim_anchor_{point.value}_{label.value}_median_m"] = float(np.median(e))
                out[f"sim_anchor_{point.value}_{label.value}_p90_m"] = float(np.percentile(e, 90))
    return out


def _label(actor: ActorState) -> ObjectClass:
    return ObjectClass.PERSON if actor.category.value == "person" else ObjectClass.VEHICLE


def _depressions(view: CameraView, actors: list[ActorState]) -> np.ndarray:
    """Angle (deg) below the horizon at which the camera sees each actor's ground position."""
    pose = view.pose
    ned = geodetic_to_ned(
        [a.lat for a in actors],
        [a.lon for a in actors],
        [a.h for a in actors],
        LocalOrigin(pose.lat, pose.lon, pose.h_ellipsoid),
    )
    return np.degrees(np.arctan2(ned[:, 2], np.hypot(ned[:, 0], ned[:, 1])))


def measure_sim_noise(n_frames: int = 600, step: int = 10) -> dict[str, float]:
    """Realistic noise (GNSS 1 m, attitude 0.5 deg, 100 m altitude, 45 deg look-down, 1 px box jitter):
    median horizontal error and the share of true errors inside the reported CE90, for the targets seen
    within 5 deg of 45 deg below the horizon, and for every target in the image (23-67 deg)."""
    errors, ce90, depression = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        sim = _sim(Path(tmp), -45.0, REALISTIC, REALISTIC_ERRORS, BOX_SIGMA_PX, seed=5)
        frames_used = 0
        for k in _sim_frames(n_frames, step):
            view, ref, state = sim.view(k)
            items = sim.object_boxes(view, state)
            if not items:
                continue
            message = Detections(
                frame=ref,
                detector="truth",
                detections=[Detection(box=b, label=_label(a), score=1.0) for a, b in items],
            )
            objects = sim.service.fixes.from_detections(message).objects
            if len(objects) != len(items):
                continue
            frames_used += 1
            actors = [a for a, _ in items]
            errors.append(_horizontal_errors(objects, actors))
            ce90.append(np.array([o.uncertainty.ce90_m for o in objects]))
            depression.append(_depressions(view, actors))
    e, c, d = np.concatenate(errors), np.concatenate(ce90), np.concatenate(depression)
    near = np.abs(d - 45.0) <= 5.0
    return {
        "sim_noise_median_error_m": float(np.median(e[near])),
        "sim_noise_ce90_coverage": float(np.mean(e[near] <= c[near])),
        "sim_noise_mean_ce90_m": float(np.mean(c[near])),
        "sim_noise_fixes": float(near.sum()),
        "sim_noise_all_median_error_m": float(np.median(e)),
        "sim_noise_all_ce90_coverage": float(np.mean(e <= c)),
        "sim_noise_all_fixes": float(e.size),
        "sim_noise_frames": float(frames_used),
    }


@dataclass
class _MotionErrors:
    """Speed and heading errors of one method, with whether the vehicle was driving steadily."""

    speed: list[float]
    heading: list[float]
    steady: list[bool]

    def add(self, speed: float, heading: float, actor: ActorState, steady: bool) -> None:
        self.speed.append(speed - actor.speed)
        self.heading.append(_angle_diff(heading, actor.heading_deg))
        self.steady.append(steady)

    def figures(self, prefix: str) -> dict[str, float]:
        speed, heading, steady = np.array(self.speed), np.array(self.heading), np.array(self.steady, dtype=bool)
        out = {
            f"{prefix}_speed_rms_mps": float(np.sqrt(np.mean(speed**2))),
            f"{prefix}_heading_rms_deg": float(np.sqrt(np.mean(heading**2))),
        }
        if steady.any():
            out[f"{prefix}_steady_speed_rms_mps"] = float(np.sqrt(np.mean(speed[steady] ** 2)))
            out[f"{prefix}_steady_heading_rms_deg"] = float(np.sqrt(np.mean(heading[steady] ** 2)))
        return out


def _steady(actor: ActorState, before: WorldState, after: WorldState) -> bool:
    """Whether a vehicle keeps its speed (within 0.3 m/s) and course (within 3 deg) over one second."""
    a, b = before.actors[actor.id - 1], after.actors[actor.id - 1]
    return abs(b.speed - a.speed) < 0.3 and abs(_angle_diff(b.heading_deg, a.heading_deg)) < 3.0


def measure_sim_motion(
    duration_s: float = 240.0,
    noise: TelemetryNoise = WANDERING,
    jitter: ErrorSigmas = WANDERING_JITTER,
    prefix: str = "sim_motion",
    seed: int = 6,
) -> dict[str, float]:
    """Speed and heading of the simulated vehicles above 3 m/s, tracked at 10 frames/s through the service
    (Kalman filter) and by the paper's one-second differencing, after each track's first 5 s; also for the
    samples where the vehicle drives steadily (no braking, accelerating or turning)."""
    kalman, differenced = _MotionErrors([], [], []), _MotionErrors([], [], [])
    published: list[bool] = []
    with tempfile.TemporaryDirectory() as tmp:
        sim = _sim(Path(tmp), -45.0, noise, REALISTIC_ERRORS, BOX_SIGMA_PX, seed, jitter)
        started: dict[int, float] = {}
        last_seen: dict[int, float] = {}
        segment: dict[int, int] = {}
        for k in range(int(duration_s * SIM_RATE_HZ)):
            t = k / SIM_RATE_HZ
            view, ref, state = sim.view(k)
            items = sim.object_boxes(view, state)
            if not items:
                continue
            track_ids = []
            for actor, _ in items:
                if last_seen.get(actor.id, -math.inf) < t - 1.5 / SIM_RATE_HZ:  # a gap: the tracker starts anew
                    segment[actor.id] = segment.get(actor.id, -1) + 1
                    started[actor.id] = t
                last_seen[actor.id] = t
                track_ids.append(f"a{actor.id}-{segment[actor.id]}")
            message = Detections(
                frame=ref,
                detector="truth",
                detections=[
                    Detection(box=b, label=_label(a), score=1.0, track_id=tid)
                    for (a, b), tid in zip(items, track_ids, strict=True)
                ],
            )
            outcome = sim.service.fixes.from_detections(message)
            by_track = {o.object_id: (o, m) for o, m in zip(outcome.objects, outcome.motions, strict=True)}
            before, after = sim.world.state_at(t - 0.5), sim.world.state_at(t + 0.5)
            for (actor, _), tid in zip(items, track_ids, strict=True):
                if _label(actor) is not ObjectClass.VEHICLE or actor.speed <= MIN_VEHICLE_SPEED_MPS:
                    continue
                if t - started[actor.id] < MOTION_SETTLE_S or tid not in by_track:
                    continue
                obj, motion = by_track[tid]
                if motion is None or motion.estimate is None:
                    continue
                steady = _steady(actor, before, after)
                published.append(obj.speed_mps is not None and obj.heading_deg is not None)
                kalman.add(motion.estimate.speed_mps, motion.estimate.heading_deg, actor, steady)
                if motion.differenced_speed_mps is not None and motion.differenced_heading_deg is not None:
                    differenced.add(motion.differenced_speed_mps, motion.differenced_heading_deg, actor, steady)
    return {
        f"{prefix}_samples": float(len(published)),
        f"{prefix}_published_share": float(np.mean(published)),
        f"{prefix}_steady_share": float(np.mean(kalman.steady)),
        **kalman.figures(f"{prefix}_kalman"),
        **differenced.figures(f"{prefix}_differenced"),
    }


def measure_sim_motion_white(duration_s: float = 240.0) -> dict[str, float]:
    """The same with the white per-frame noise of the CE90 run (a harsher, less realistic case)."""
    return measure_sim_motion(duration_s, REALISTIC, REALISTIC_ERRORS, "sim_motion_white", seed=7)


def _angle_diff(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0


Measure = Callable[[], dict[str, float]]
GROUPS: dict[str, tuple[Measure, ...]] = {
    "rates": (measure_fixes_per_s, measure_fixes_with_uncertainty_per_s, measure_dem_fixes_per_s),
    "latency": (measure_event_latency_ms,),
    "sim": (
        measure_sim_round_trip,
        measure_sim_anchor_error,
        measure_sim_noise,
        measure_sim_motion,
        measure_sim_motion_white,
    ),
}
QUICK_GROUPS: dict[str, tuple[Measure, ...]] = {
    "rates": (
        lambda: measure_fixes_per_s(1),
        lambda: measure_fixes_with_uncertainty_per_s(1),
        lambda: measure_dem_fixes_per_s(1),
    ),
    "latency": (lambda: measure_event_latency_ms(5),),
    "sim": (
        lambda: measure_sim_round_trip(4),
        lambda: measure_sim_anchor_error(6),
        lambda: measure_sim_noise(30),
        lambda: measure_sim_motion(8.0),
        lambda: measure_sim_motion_white(8.0),
    ),
}
"""The same measurements on small sizes (for the test suite: that the bench runs, not its figures)."""


def main(argv: list[str] | None = None) -> None:
    """Run the chosen measurements (all by default) and print them as one JSON object."""
    parser = argparse.ArgumentParser(prog="python -m bench.localization", description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=sorted(GROUPS), default=list(GROUPS), help="measurement groups")
    parser.add_argument("--quick", action="store_true", help="one repeat, 5 events, short simulated flights")
    args = parser.parse_args(argv)
    groups = QUICK_GROUPS if args.quick else GROUPS
    result: dict[str, float] = {}
    for group in args.only:
        for k, measure in enumerate(groups[group]):
            started = time.perf_counter()
            result.update(measure())
            logger.info("%s took %.1f s", GROUPS[group][k].__name__, time.perf_counter() - started)
    print(json.dumps({**{k: round(v, 4) for k, v in result.items()}, "quick": args.quick}))


if __name__ == "__main__":
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logger.setLevel(logging.INFO)
    main()
