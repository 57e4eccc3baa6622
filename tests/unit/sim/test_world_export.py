"""Export: VisDrone, YOLO and COCO that the detection data loader reads back, MOT, truth, telemetry, DEM."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from evaluation.detection.datasets import load_dataset
from services.localization.georef_cli import run as georef
from services.sim.world.config import WorldConfig
from services.sim.world.export import ExportSummary, export_dataset
from services.sim.world.scene import World
from shared.geometry.surface import HeightGrid
from shared.protocols import read_telemetry_file
from shared.protocols.jsonl import parse_jsonl


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory, small_cfg: WorldConfig) -> ExportSummary:
    out = tmp_path_factory.mktemp("export")
    return export_dataset(
        out,
        seed=small_cfg.seed,
        n_frames=3,
        cameras=("uav1/rgb", "mast1/thermal"),
        variants=("day",),
        frame_interval_s=2.0,
        world=small_cfg,
        progress=False,
    )


def _boxes(samples: list) -> dict[str, list[tuple[str, float, float, float, float]]]:
    return {s.image.name: sorted((b.label, b.x1, b.y1, b.x2, b.y2) for b in s.objects) for s in samples}


def test_summary_and_layout(exported: ExportSummary) -> None:
    assert [s.name for s in exported.sequences] == ["uav1_rgb_day", "mast1_thermal_day"]
    assert exported.frames == 6 and exported.objects > 0
    root = exported.out_dir
    for name in ("coco.json", "data.yaml", "meta.json", "dem.npz"):
        assert (root / name).is_file()
    meta = json.loads((root / "meta.json").read_text())
    assert meta["classes"]["visdrone"] == {"1": "pedestrian", "4": "car", "5": "van", "6": "truck"}


def test_visdrone_yolo_coco_read_back_alike(exported: ExportSummary) -> None:
    for seq in exported.sequences:
        d = exported.out_dir / seq.name
        vis = _boxes(load_dataset(d / "images", d / "visdrone", "visdrone"))
        yolo = _boxes(load_dataset(d / "images", d / "labels", "yolo"))
        coco = _boxes(load_dataset(d / "images", d / "coco", "coco"))
        assert len(vis) == 3 and vis.keys() == yolo.keys() == coco.keys()
        assert sum(len(v) for v in vis.values()) == seq.objects
        for name, boxes in vis.items():
            assert [b[0] for b in boxes] == [b[0] for b in yolo[name]] == [b[0] for b in coco[name]]
            for y, c in zip(yolo[name], coco[name], strict=True):
                assert np.allclose(y[1:], c[1:], atol=0.02)
                covering = [
                    v
                    for v in boxes
                    if v[0] == c[0]
                    and v[1] <= c[1] + 0.01
                    and v[2] <= c[2] + 0.01
                    and v[3] >= c[3] - 0.01
                    and v[4] >= c[4] - 0.01
                ]
                assert any(max(abs(a - b) for a, b in zip(v[1:], c[1:], strict=True)) < 1.0 for v in covering)
    top = json.loads((exported.out_dir / "coco.json").read_text())
    assert len(top["images"]) == 6 and len(top["annotations"]) == exported.objects


def test_mot_truth_and_poses(exported: ExportSummary) -> None:
    for seq in exported.sequences:
        d = exported.out_dir / seq.name
        rows = [line.split(",") for line in (d / "gt" / "gt.txt").read_text().splitlines()]
        assert len(rows) == seq.objects
        assert all(len(r) == 9 and 1 <= int(r[0]) <= 3 and r[7] in ("1", "3") for r in rows)
        truth = [json.loads(line) for line in (d / "truth.jsonl").read_text().splitlines()]
        assert sum(t["labelled"] for t in truth) == seq.objects
        assert all(-90 <= t["lat"] <= 90 and t["class"] in ("person", "vehicle") for t in truth)
        poses = [json.loads(line) for line in (d / "frames.jsonl").read_text().splitlines()]
        assert [p["frame"] for p in poses] == [1, 2, 3]
        assert (d / "seqinfo.ini").read_text().count("seqLength=3") == 1


def test_telemetry_streams_parse(exported: ExportSummary) -> None:
    d = exported.out_dir / exported.sequences[0].name
    samples, problems = parse_jsonl((d / "telemetry.jsonl").read_bytes())
    assert not problems and len(samples) >= 40
    assert samples[0].asset == "uav1" and samples[0].position.alt_ref.value == "ellipsoid"
    assert (d / "telemetry.tlog").stat().st_size > 0 and (d / "telemetry.klv").stat().st_size > 0


def test_dem_is_the_world_ground(exported: ExportSummary, small_world: World) -> None:
    dem = HeightGrid.load_npz(Path(exported.out_dir) / "dem.npz")
    assert isinstance(small_world.ground, HeightGrid)
    assert np.array_equal(dem.heights, small_world.ground.heights)


def test_exported_klv_reports_where_the_sensor_looks_and_georef_agrees(exported: ExportSummary) -> None:
    d = exported.out_dir / "uav1_rgb_day"
    samples, problems = read_telemetry_file(d / "telemetry.klv")
    assert problems == [] and samples
    assert all(s.frame_center is not None and s.frame_corners is not None and s.slant_range_m for s in samples)
    meta = json.loads((exported.out_dir / "meta.json").read_text())
    argv = [str(d / "telemetry.klv"), "--json", "--size", "1280x720", "--calibration", str(d / "calibration.json")]
    argv += ["--dem", str(exported.out_dir / "dem.npz"), "--geoid-undulation", str(meta["geoid_undulation_m"])]
    out, err = io.StringIO(), io.StringIO()
    assert georef(argv, out, err) == 0, err.getvalue()
    summary = json.loads(out.getvalue().splitlines()[-1])["summary"]
    assert summary["georeferenced"] == len(samples)
    assert summary["centre_fraction_of_slant_range"]["median"] < 0.01
    assert summary["corner_fraction_of_slant_range"]["median"] < 0.01
