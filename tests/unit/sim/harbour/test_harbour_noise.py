"""Sea surface statistics and the noise of the reported GNSS/IMU pose."""

from __future__ import annotations

import numpy as np
import pytest

from services.sim.harbour import HarbourConfig, HarbourWorld, SeaConfig, SeaState
from services.sim.harbour.config import SEA_PRESETS, PoseNoiseConfig
from services.sim.harbour.waves import WaveField


def test_wave_height_follows_the_sea_state() -> None:
    spread = {}
    for state in SeaState:
        waves = WaveField.from_config(SeaConfig(state=state), np.random.default_rng(1))
        assert abs(waves.significant_height_m - SEA_PRESETS[state].significant_wave_height_m) < 1e-9
        grid = np.random.default_rng(2).uniform(-300.0, 300.0, (20000, 2))
        heights = waves.height(grid, 7.0)
        assert abs(heights.mean()) < 0.1 * heights.std()
        spread[state] = heights.std()
    assert spread[SeaState.CALM] < spread[SeaState.SLIGHT] < spread[SeaState.CHOPPY]


def test_choppy_sea_rocks_the_usvs_and_returns_more_clutter() -> None:
    calm = HarbourWorld(HarbourConfig(sea=SeaConfig(state=SeaState.CALM)), 8)
    choppy = HarbourWorld(HarbourConfig(sea=SeaConfig(state=SeaState.CHOPPY)), 8)
    tilt: dict[str, list[float]] = {"calm": [], "choppy": []}
    for name, world in (("calm", calm), ("choppy", choppy)):
        for t in np.arange(0.0, 10.0, 0.5):
            pose = world.true_pose(0, world.snapshot(float(t)))
            tilt[name].append(float(np.hypot(pose.roll_deg, pose.pitch_deg)))
    assert np.mean(tilt["choppy"]) > 2 * np.mean(tilt["calm"])
    water = [int(np.sum(w.pair(1.0).scan_of("usv_a").cloud.labels == 0)) for w in (calm, choppy)]
    assert water[1] > 3 * water[0]


def test_reported_pose_noise_has_the_configured_spread() -> None:
    noise = PoseNoiseConfig(position_sigma_m=1.5, altitude_sigma_m=2.0, heading_sigma_deg=0.8, attitude_sigma_deg=0.3)
    world = HarbourWorld(HarbourConfig(pose_noise=noise), 3)
    true = world.true_pose(0, world.snapshot(0.0))
    rng = np.random.default_rng(0)
    reports = [world.reported_pose(true, rng) for _ in range(3000)]
    err = np.array([np.asarray(r.enu) - np.asarray(true.enu) for r in reports])
    heading = np.array([(r.heading_deg - true.heading_deg + 180.0) % 360.0 - 180.0 for r in reports])
    roll = np.array([r.roll_deg - true.roll_deg for r in reports])
    np.testing.assert_allclose(err.std(axis=0), [1.5, 1.5, 2.0], rtol=0.06)
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=0.12)
    assert abs(heading.std() - 0.8) < 0.05 and abs(heading.mean()) < 0.05
    assert abs(roll.std() - 0.3) < 0.02
    lla = world.frame.to_wgs84(reports[0].enu)
    np.testing.assert_allclose([reports[0].lat_deg, reports[0].lon_deg, reports[0].alt_m], lla)


def test_scans_carry_true_and_noisy_poses() -> None:
    exact = HarbourWorld(
        HarbourConfig(
            pose_noise=PoseNoiseConfig(
                position_sigma_m=0, altitude_sigma_m=0, heading_sigma_deg=0, attitude_sigma_deg=0, velocity_sigma_m_s=0
            )
        ),
        2,
    )
    scan = exact.pair(0.5).scans[0]
    assert scan.reported_pose == scan.true_pose
    noisy = HarbourWorld(HarbourConfig(), 2).pair(0.5).scans[0]
    assert noisy.true_pose == scan.true_pose
    assert noisy.reported_pose.enu != noisy.true_pose.enu
    lidar = HarbourConfig().usvs[0].lidar
    lever = noisy.sensor_to_enu()[:3, 3] - np.asarray(noisy.true_pose.enu)
    assert np.linalg.norm(lever) == pytest.approx(np.hypot(lidar.mount_forward_m, lidar.mount_height_m))
    assert not np.allclose(noisy.sensor_to_enu(reported=True), noisy.sensor_to_enu())
