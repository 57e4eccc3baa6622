"""Shared fixtures of the camera-world tests: one small seeded world and its cameras, built once."""

from __future__ import annotations

import pytest

from services.sim.world.config import WorldConfig
from services.sim.world.presets import resolve
from services.sim.world.render import RenderOptions
from services.sim.world.scene import World, get_world
from services.sim.world.simcam import SimulatedCamera

SMALL = WorldConfig(seed=11, half_extent_m=220.0, n_people=24, n_buildings=8, vehicles_per_route=3, n_parked=4)


@pytest.fixture(scope="session")
def small_cfg() -> WorldConfig:
    """The config of the small test world."""
    return SMALL


@pytest.fixture(scope="session")
def small_world() -> World:
    """A 440 m world with relief (built once per session)."""
    return get_world(SMALL)


@pytest.fixture(scope="session")
def uav_cam(small_world: World) -> SimulatedCamera:
    """The survey UAV's RGB camera, over the small world, without sensor noise."""
    cam = resolve("uav1/rgb")
    cam = cam.model_copy(
        update={"flight": cam.flight.model_copy(update={"survey_width_m": 300.0, "survey_height_m": 240.0})}
    )
    return SimulatedCamera(small_world, cam, 11, RenderOptions(sensor_noise=False))


@pytest.fixture(scope="session")
def mast_cam(small_world: World) -> SimulatedCamera:
    """The thermal mast camera of the small world."""
    return SimulatedCamera(small_world, resolve("mast1/thermal"), 11, RenderOptions())
