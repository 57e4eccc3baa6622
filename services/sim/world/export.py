"""Export rendered sequences with annotations (VisDrone, YOLO, COCO, MOT), WGS84 truth and telemetry streams.

Layout under ``out_dir`` (one folder per sequence ``{asset}_{camera}_{variant}``)::

    meta.json  data.yaml  coco.json  dem.npz | ground.json
    <seq>/images/<seq>_000001.jpg    <seq>/labels/<seq>_000001.txt (YOLO)
    <seq>/visdrone/<seq>_000001.txt  <seq>/coco/annotations.json   <seq>/data.yaml
    <seq>/gt/gt.txt  <seq>/seqinfo.ini (MOT)   <seq>/truth.jsonl (WGS84 per object and frame)
    <seq>/frames.jsonl (true camera pose per frame)   <seq>/calibration.json
    <seq>/telemetry.jsonl  <seq>/telemetry_truth.jsonl  <seq>/telemetry.tlog (MAVLink)  <seq>/telemetry.klv
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import cv2
from tqdm import tqdm

from services.sim.world.config import WorldConfig
from services.sim.world.footprint import OffTerrain, reported_pose, sensor_view
from services.sim.world.formats import (
    CocoBuilder,
    mot_lines,
    truth_record,
    visdrone_lines,
    yolo_data_yaml,
    yolo_lines,
)
from services.sim.world.presets import PRESETS, build_rig, resolve
from services.sim.world.render import RenderOptions
from services.sim.world.scene import World, get_world
from services.sim.world.simcam import Frame, SimulatedCamera
from services.sim.world.telemetry import TelemetryNoise, TelemetrySample, as_msl, to_contract
from shared.contracts.telemetry import Telemetry
from shared.geometry.camera import CalibrationFile, save_calibration
from shared.geometry.surface import HeightGrid
from shared.protocols.jsonl import write_jsonl
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import TlogWriter
from shared.protocols.sample import to_unix_us
from shared.protocols.st0601 import encode_local_set

logger = logging.getLogger(__name__)

VARIANTS = ("day", "night")
DAY_EPOCH = datetime(2025, 5, 14, 9, 0, 0, tzinfo=UTC)
NIGHT_EPOCH = datetime(2025, 5, 14, 20, 30, 0, tzinfo=UTC)
BOOT_LEAD_S = 60.0
"""The simulated autopilot booted this long before world time 0 (MAVLink time_boot_ms)."""
TELEMETRY_MARGIN_S = 1.0


@dataclass
class SequenceSummary:
    """What one exported sequence holds."""

    name: str
    camera: str
    variant: str
    frames: int
    objects: int
    telemetry_samples: int


@dataclass
class ExportSummary:
    """What an export wrote."""

    out_dir: Path
    sequences: list[SequenceSummary] = field(default_factory=list)

    @property
    def frames(self) -> int:
        """Frames written, all sequences."""
        return sum(s.frames for s in self.sequences)

    @property
    def objects(self) -> int:
        """Object annotations written, all sequences."""
        return sum(s.objects for s in self.sequences)


def export_dataset(
    out_dir: Path | str,
    seed: int = 7,
    n_frames: int = 100,
    cameras: Sequence[str] = ("uav1/rgb", "mast1/thermal"),
    variants: Sequence[str] = VARIANTS,
    *,
    start_s: float = 0.0,
    frame_interval_s: float | None = None,
    image_format: str = "jpg",
    jpeg_quality: int = 92,
    min_visible_px: int = 4,
    sensor_noise: bool = True,
    motion_blur: bool = False,
    telemetry_noise: TelemetryNoise | None = None,
    world: WorldConfig | None = None,
    progress: bool = True,
) -> ExportSummary:
    """Render ``n_frames`` per camera and variant and write images, annotations, truth and telemetry.

    ``cameras`` are preset names (``asset/camera``, see :data:`services.sim.world.presets.PRESETS`);
    ``variants`` any of ``day``/``night``. Frames are ``frame_interval_s`` apart (default: the camera's frame
    period) from world time ``start_s``. Objects with fewer than ``min_visible_px`` visible pixels are left out
    of the annotations (the WGS84 truth keeps every object in view).
    """
    if image_format not in ("jpg", "png"):
        raise ValueError("image_format must be jpg or png")
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        raise ValueError(f"unknown variants {bad}; use {VARIANTS}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = (world or WorldConfig()).model_copy(update={"seed": seed})
    w = get_world(cfg)
    presets = [resolve(c) for c in cameras]
    summary = ExportSummary(out)
    coco = CocoBuilder()
    total = len(presets) * len(variants) * n_frames
    bar = tqdm(total=total, desc="sim export", unit="frame", disable=not progress)
    for cam in presets:
        for variant in variants:
            options = RenderOptions(night=variant == "night", sensor_noise=sensor_noise, motion_blur=motion_blur)
            simcam = SimulatedCamera(w, cam, seed, options, telemetry_noise)
            interval = frame_interval_s if frame_interval_s is not None else 1.0 / cam.spec.fps
            writer = _SequenceWriter(
                out,
                f"{cam.asset}_{cam.spec.name}_{variant}",
                simcam,
                variant,
                image_format,
                jpeg_quality,
                min_visible_px,
                coco,
            )
            for i in range(n_frames):
                writer.add(simcam.frame(i, start_s + i * interval))
                bar.update(1)
            summary.sequences.append(writer.close(start_s, start_s + (n_frames - 1) * interval, interval))
    bar.close()
    (out / "coco.json").write_text(coco.dumps(f"INUS simulated world, seed {seed}"))
    images = [f"{s.name}/images" for s in summary.sequences]
    (out / "data.yaml").write_text(yolo_data_yaml(str(out.resolve()), images, images))
    _write_ground(w, out)
    (out / "meta.json").write_text(json.dumps(_meta(w, summary), indent=2))
    logger.info("exported %d frames, %d objects to %s", summary.frames, summary.objects, out)
    return summary


def epoch_of(variant: str) -> datetime:
    """UTC time of world time 0 for a variant."""
    return NIGHT_EPOCH if variant == "night" else DAY_EPOCH


class _SequenceWriter:
    """Writes one sequence's files as frames arrive."""

    def __init__(
        self,
        root: Path,
        name: str,
        simcam: SimulatedCamera,
        variant: str,
        image_format: str,
        jpeg_quality: int,
        min_visible_px: int,
        coco: CocoBuilder,
    ) -> None:
        self.name = name
        self.dir = root / name
        for sub in ("images", "labels", "visdrone", "gt", "coco"):
            (self.dir / sub).mkdir(parents=True, exist_ok=True)
        self.simcam = simcam
        self.variant = variant
        self.epoch = epoch_of(variant)
        self.ext = image_format
        self.params = [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality] if image_format == "jpg" else []
        self.min_visible = min_visible_px
        self.coco = coco
        self.seq_coco = CocoBuilder()
        self.frames = 0
        self.objects = 0
        self._gt = (self.dir / "gt" / "gt.txt").open("w")
        self._truth = (self.dir / "truth.jsonl").open("w")
        self._poses = (self.dir / "frames.jsonl").open("w")
        spec = simcam.cam.spec
        self.width, self.height = spec.width, spec.height

    def add(self, frame: Frame) -> None:
        """Write one frame: image, labels in every format, truth and pose lines."""
        n = frame.seq + 1
        stem = f"{self.name}_{n:06d}"
        image_rel = f"images/{stem}.{self.ext}"
        cv2.imwrite(str(self.dir / image_rel), frame.result.image, self.params)
        labelled = [o for o in frame.result.truths if o.visible_px >= self.min_visible]
        (self.dir / "labels" / f"{stem}.txt").write_text(yolo_lines(labelled, self.width, self.height))
        (self.dir / "visdrone" / f"{stem}.txt").write_text(visdrone_lines(labelled))
        self._gt.write(mot_lines(n, labelled))
        capture = (self.epoch + timedelta(seconds=frame.t)).isoformat()
        for o in frame.result.truths:
            rec = truth_record(o, frame=n, t=frame.t, capture_time=capture, labelled=o.visible_px >= self.min_visible)
            self._truth.write(json.dumps(rec) + "\n")
        self._poses.write(json.dumps(_pose_record(frame, n, capture)) + "\n")
        extra = {"sequence": self.name, "frame": n, "capture_time": capture}
        self.coco.add(f"{self.name}/{image_rel}", self.width, self.height, labelled, **extra)
        self.seq_coco.add(f"{stem}.{self.ext}", self.width, self.height, labelled, **extra)
        self.frames += 1
        self.objects += len(labelled)

    def close(self, t0: float, t1: float, interval: float) -> SequenceSummary:
        """Write the per-sequence files that need every frame (telemetry, MOT info, COCO, calibration)."""
        self._gt.close()
        self._truth.close()
        self._poses.close()
        n_tel = self._telemetry(t0 - TELEMETRY_MARGIN_S, t1 + TELEMETRY_MARGIN_S)
        spec = self.simcam.cam.spec
        (self.dir / "seqinfo.ini").write_text(
            f"[Sequence]\nname={self.name}\nimDir=images\nframeRate={1.0 / interval:g}\nseqLength={self.frames}\n"
            f"imWidth={spec.width}\nimHeight={spec.height}\nimExt=.{self.ext}\n"
        )
        (self.dir / "coco" / "annotations.json").write_text(self.seq_coco.dumps(self.name))
        (self.dir / "data.yaml").write_text(yolo_data_yaml(str(self.dir.resolve()), ["images"], ["images"]))
        calib = CalibrationFile.from_intrinsics(self.simcam.rig.view_at(t0).intrinsics, camera=self.simcam.cam.key)
        save_calibration(self.dir / "calibration.json", calib)
        return SequenceSummary(self.name, self.simcam.cam.key, self.variant, self.frames, self.objects, n_tel)

    def _telemetry(self, t0: float, t1: float) -> int:
        stream = self.simcam.telemetry
        rate = stream.noise.rate_hz
        ks = range(math.floor(t0 * rate), math.ceil(t1 * rate) + 1)
        samples: list[TelemetrySample] = [stream.sample(k) for k in ks]
        asset = self.simcam.cam.asset
        reported = [to_contract(s, asset, self.epoch) for s in samples]
        with (self.dir / "telemetry.jsonl").open("wb") as f:
            write_jsonl(reported, f)
        with (self.dir / "telemetry_truth.jsonl").open("wb") as f:
            write_jsonl([to_contract(s, asset, self.epoch, reported=False) for s in samples], f)
        n_geoid = self.simcam.world.cfg.geoid_undulation_m
        msl = [as_msl(r, n_geoid) for r in reported]
        encoder = MavlinkEncoder(system_id=1)
        with (self.dir / "telemetry.tlog").open("wb") as f:
            tlog = TlogWriter(f)
            last_second = None
            for s, m in zip(samples, msl, strict=True):
                boot_ms = round((s.t_stamp + BOOT_LEAD_S) * 1000)
                utc_us = to_unix_us(self.epoch + timedelta(seconds=s.t_stamp))
                if last_second != math.floor(s.t_stamp):
                    last_second = math.floor(s.t_stamp)
                    tlog.write(encoder.system_time(boot_ms, time_unix_us=utc_us), utc_us)
                home = None if m.home_alt_m is None else m.home_alt_m
                for frame in encoder.telemetry_frames(m, boot_ms, home_alt_msl_m=home):
                    tlog.write(frame, utc_us)
        with (self.dir / "telemetry.klv").open("wb") as f:
            for s, m in zip(samples, msl, strict=True):
                f.write(encode_local_set(telemetry_to_local_set(self._with_footprint(s, m, n_geoid))))
        return len(samples)

    def _with_footprint(self, sample: TelemetrySample, message: Telemetry, n_geoid: float) -> Telemetry:
        """The sample with the frame centre and corners its sensor reports (ST 0601), where it sees the ground."""
        intrinsics = self.simcam.cam.spec.intrinsics(sample.zoom)
        try:
            view = sensor_view(reported_pose(sample), intrinsics, self.simcam.world.ground)
        except OffTerrain:
            return message
        return message.model_copy(update=view.contract_fields(n_geoid))


def _pose_record(frame: Frame, n: int, capture: str) -> dict[str, object]:
    v = frame.view
    k = v.intrinsics
    return {
        "frame": n,
        "t": frame.t,
        "capture_time": capture,
        "lat": v.pose.lat,
        "lon": v.pose.lon,
        "h_ellipsoid_m": v.pose.h_ellipsoid,
        "R_cam_to_ned": v.pose.R_cam_to_ned.round(12).tolist(),
        "platform_ypr_deg": [v.platform.attitude.yaw_deg, v.platform.attitude.pitch_deg, v.platform.attitude.roll_deg],
        "gimbal_ypr_deg": [v.gimbal.yaw_deg, v.gimbal.pitch_deg, v.gimbal.roll_deg],
        "gimbal_frame": "platform",
        "zoom": v.zoom,
        "intrinsics": {
            "width": k.width,
            "height": k.height,
            "fx": k.fx,
            "fy": k.fy,
            "cx": k.cx,
            "cy": k.cy,
            "k1": k.distortion.k1,
            "k2": k.distortion.k2,
            "k3": k.distortion.k3,
            "p1": k.distortion.p1,
            "p2": k.distortion.p2,
        },
    }


def _write_ground(world: World, out: Path) -> None:
    if isinstance(world.ground, HeightGrid):
        world.ground.save_npz(out / "dem.npz")
    else:
        (out / "ground.json").write_text(json.dumps({"ellipsoid_height_m": world.ground.height}))


def _meta(world: World, summary: ExportSummary) -> dict[str, object]:
    return {
        "format": "inus-sim-export",
        "version": 1,
        "world": world.cfg.model_dump(),
        "map_frame_proj4": world.frame.proj4,
        "ground": "dem.npz" if isinstance(world.ground, HeightGrid) else "ground.json",
        "height_reference": "wgs84_ellipsoid",
        "geoid_undulation_m": world.cfg.geoid_undulation_m,
        "epochs_utc": {v: epoch_of(v).isoformat() for v in VARIANTS},
        "classes": {
            "yolo": {"0": "person", "1": "vehicle"},
            "coco": {"1": "person", "2": "vehicle"},
            "visdrone": {"1": "pedestrian", "4": "car", "5": "van", "6": "truck"},
            "mot": {"1": "person", "3": "vehicle"},
        },
        "sequences": [s.__dict__ for s in summary.sequences],
    }


def write_localization_inputs(out_dir: str | Path, seed: int = 7, cameras: tuple[str, ...] = ()) -> dict[str, Path]:
    """Write what localization needs to know about the world: its ground and each camera's calibration.

    Returns ``{"ground": path, "<asset>/<camera>": calibration path, ...}``; the files are
    ``dem.npz`` (or ``ground.json``) and ``<asset>-<camera>.json`` at zoom 1.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = get_world(WorldConfig(seed=seed))
    _write_ground(world, out)
    written: dict[str, Path] = {"ground": out / ("dem.npz" if isinstance(world.ground, HeightGrid) else "ground.json")}
    for key in cameras or tuple(PRESETS):
        cam = resolve(key)
        rig = build_rig(world, cam, seed)
        calib = CalibrationFile.from_intrinsics(rig.view_at(0.0).intrinsics, camera=key)
        path = out / f"{key.replace('/', '-')}.json"
        save_calibration(path, calib)
        written[key] = path
    return written
