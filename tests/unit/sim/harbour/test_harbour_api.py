"""The training scene generator, the export, and the LiDAR throughput figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from services.sim.harbour import LidarModel, SeaState, export_scans, generate_pair
from services.sim.harbour.bench import lidar_scans_per_s
from services.sim.harbour.labels import USV_IDS, ObjectKind
from shared.pointcloud import read_point_cloud


def test_generate_pair_honours_its_arguments() -> None:
    pair = generate_pair(17, SeaState.SLIGHT, 9, lidar=LidarModel.VLP16, kind_weights=(1.0, 0.0, 0.0))
    assert pair.sea_state == "slight"
    assert all(scan.beams == 16 for scan in pair.scans)
    kinds = [o.kind for o in pair.objects]
    assert kinds[:2] == [ObjectKind.USV, ObjectKind.USV]
    assert kinds[2:] == [ObjectKind.BUOY] * 9
    assert pair.partner_of("usv_a").object_id == USV_IDS[1]


def test_generate_pair_varies_with_the_seed_and_repeats_with_it() -> None:
    a, b, again = generate_pair(1, n_obstacles=6), generate_pair(2, n_obstacles=6), generate_pair(1, n_obstacles=6)
    assert a.record() == again.record()
    assert a.record() != b.record()
    shapes = {o.shape for seed in range(6) for o in generate_pair(seed, n_obstacles=8).objects}
    assert {"cylinder", "sphere", "cone", "usv"} <= shapes
    assert shapes & {"cabin_boat", "open_boat"}
    assert shapes & {"work_vessel", "cargo_vessel"}


def test_generate_pair_refuses_bad_arguments() -> None:
    with pytest.raises(ValueError, match="n_obstacles"):
        generate_pair(0, n_obstacles=-1)
    with pytest.raises(ValueError, match="kind_weights"):
        generate_pair(0, kind_weights=(0.0, 0.0, 0.0))


def test_export_writes_labelled_pcds_and_json_lines(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    summary = export_scans(tmp_path, seed=4, n_pairs=2, interval_s=0.5)
    assert "harbour export" in capsys.readouterr().err
    lines = (tmp_path / "pairs.jsonl").read_text().splitlines()
    assert summary.pairs == len(lines) == 2 and summary.scans == 4
    total = 0
    for line in lines:
        record = json.loads(line)
        for scan in record["scans"]:
            cloud = read_point_cloud(tmp_path / scan["file"])
            assert len(cloud) == scan["points"]
            assert cloud.labels is not None
            for obj in record["objects"]:
                assert obj["points"][scan["usv"]] == int(np.sum(cloud.labels == obj["id"]))
            assert set(scan["true_pose"]) == set(scan["reported_pose"]) >= {"lat_deg", "lon_deg", "heading_deg"}
            total += len(cloud)
    assert total == summary.points
    assert [json.loads(line)["t_s"] for line in lines] == [0.0, 0.5]
    scene = json.loads((tmp_path / "scene.json").read_text())
    assert scene["labels"]["2"] == "usv_a" and scene["seed"] == 4


def test_export_can_draw_a_new_scene_per_pair(tmp_path: Path) -> None:
    export_scans(tmp_path, seed=9, n_pairs=2, new_scene_per_pair=True, progress=False)
    records = [json.loads(line) for line in (tmp_path / "pairs.jsonl").read_text().splitlines()]
    assert [r["seed"] for r in records] == [9, 10]
    assert records[0]["objects"] != records[1]["objects"]


def test_lidar_keeps_ten_scans_per_second_on_one_core() -> None:
    assert lidar_scans_per_s(beams=32, azimuth_resolution_deg=0.2, seconds=1.0) >= 10.0
