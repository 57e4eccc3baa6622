"""Hand-made harbour scenes on a flat, clutter-free sea, for geometric tests of the LiDAR simulation."""

from __future__ import annotations

from services.sim.harbour.bodies import Body, Path
from services.sim.harbour.config import HarbourConfig, LidarConfig, LidarModel, SeaConfig, UsvConfig
from services.sim.harbour.labels import USV_IDS, ObjectKind
from services.sim.harbour.layout import Layout, usv_mesh
from services.sim.harbour.meshes import cylinder
from services.sim.harbour.world import HarbourWorld

Spot = tuple[float, float]


def exact_lidar(model: LidarModel = LidarModel.HDL32) -> LidarConfig:
    """A LiDAR without noise, dropout or detection threshold."""
    return LidarConfig(model=model, range_noise_m=0.0, dropout=0.0, min_return=0.0, intensity_noise=0.0)


def flat_config(model: LidarModel = LidarModel.HDL32) -> HarbourConfig:
    """Flat sea, no clutter, exact LiDARs."""
    lidar = exact_lidar(model)
    return HarbourConfig(
        sea=SeaConfig(significant_wave_height_m=0.0, clutter_fraction=0.0),
        usvs=(UsvConfig(name="usv_a", lidar=lidar), UsvConfig(name="usv_b", lidar=lidar)),
    )


def usv_body(index: int, xy: Spot, config: HarbourConfig, length: float = 3.0) -> Body:
    """USV ``index`` at rest at ``xy``, heading east."""
    lidar = config.usvs[index].lidar
    mesh, head = usv_mesh(length, lidar.mount_height_m, lidar.mount_forward_m)
    return Body(USV_IDS[index], ObjectKind.USV, "usv", mesh, length, 0.42 * length, 0.6, Path(xy, 0.0, 0.0), head)


def buoy(object_id: int, xy: Spot, radius: float = 1.0, height: float = 2.0) -> Body:
    """A cylindrical buoy at rest at ``xy``."""
    mesh = cylinder(radius, -0.3 * height, height)
    return Body(object_id, ObjectKind.BUOY, "cylinder", mesh, 2 * radius, 2 * radius, 0.7, Path(xy, 0.0, 0.0))


def make_world(
    obstacles: list[Body], partner: Spot = (0.0, -400.0), config: HarbourConfig | None = None
) -> HarbourWorld:
    """A world with USV A at the origin heading east, USV B at ``partner`` and the given obstacles."""
    cfg = config if config is not None else flat_config()
    bodies = (usv_body(0, (0.0, 0.0), cfg), usv_body(1, partner, cfg), *obstacles)
    return HarbourWorld(cfg, 0, layout=Layout(bodies=bodies, coast=None))
