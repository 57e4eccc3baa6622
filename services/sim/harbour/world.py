"""The simulated harbour at any instant: bodies on the waves, both USVs' LiDAR scans and the ground truth."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from services.sim.harbour.bodies import BodyState, body_state
from services.sim.harbour.config import HarbourConfig
from services.sim.harbour.geo import EnuFrame
from services.sim.harbour.labels import LAND, WATER, ObjectKind
from services.sim.harbour.layout import Layout, build_layout
from services.sim.harbour.lidar import Clutter, Lidar, TriangleSoup, cast, random_phase
from services.sim.harbour.meshes import Mesh, disc_grid
from services.sim.harbour.records import ObjectTruth, Pose, Scan, ScanPair, heading_from_yaw
from services.sim.harbour.waves import WaveField
from shared.pointcloud import PointCloud

logger = logging.getLogger(__name__)

WATER_REFLECTIVITY = 0.05
LAND_REFLECTIVITY = 0.3
_LAYOUT, _WAVES, _SCAN = 0, 1, 2


@dataclass(frozen=True)
class Snapshot:
    """Every body's state and world-frame vertices at time ``t_s``."""

    t_s: float
    states: tuple[BodyState, ...]
    vertices: tuple[NDArray[np.float64], ...]


class HarbourWorld:
    """A seeded harbour: the same seed and config give the same scene, paths, waves and scans.

    Random streams are keyed by purpose (layout, waves, per-scan noise keyed by USV and time in ms), so a
    scan does not depend on which scans were taken before it.
    """

    def __init__(self, config: HarbourConfig, seed: int, *, threads: int = 1, layout: Layout | None = None) -> None:
        """Draw the scene from ``seed``, or take a hand-made ``layout`` (its first two bodies are the USVs)."""
        if seed < 0:
            raise ValueError("seed must be >= 0")
        self.config = config
        self.seed = seed
        self.threads = threads
        self.layout: Layout = build_layout(config, self._rng(_LAYOUT)) if layout is None else layout
        if (
            len(self.layout.bodies) < 2
            or self.layout.bodies[0].kind != ObjectKind.USV
            or self.layout.bodies[1].kind != ObjectKind.USV
        ):
            raise ValueError("a layout starts with the two USVs")
        self.waves = WaveField.from_config(config.sea, self._rng(_WAVES))
        self.clutter = Clutter(
            fraction=config.sea.preset().clutter_fraction,
            elevation_sigma_m=config.sea.preset().clutter_elevation_sigma_m,
        )
        scene = config.scene
        self.frame = EnuFrame(scene.origin_lat_deg, scene.origin_lon_deg, scene.origin_alt_m)
        self.lidars = tuple(Lidar(usv.lidar) for usv in config.usvs)
        self._land = self.layout.coast.mesh() if self.layout.coast is not None else None
        self._sea = tuple(self._sea_mesh(usv.lidar.max_range_m) for usv in config.usvs)

    def _rng(self, *key: int) -> np.random.Generator:
        return np.random.Generator(np.random.PCG64(np.random.SeedSequence([self.seed, *key])))

    def _sea_mesh(self, max_range: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        return disc_grid(1.02 * max_range, self.config.sea.grid_spacing_m)

    @property
    def usv_names(self) -> tuple[str, str]:
        """Names of the two USVs."""
        return self.config.usvs[0].name, self.config.usvs[1].name

    def snapshot(self, t_s: float) -> Snapshot:
        """State of every body at ``t_s`` (s since the scene started)."""
        if t_s < 0:
            raise ValueError("time must be >= 0")
        states = tuple(body_state(body, self.waves, t_s) for body in self.layout.bodies)
        vertices = tuple(
            body.mesh.transformed(state.matrix) for body, state in zip(self.layout.bodies, states, strict=True)
        )
        return Snapshot(t_s=t_s, states=states, vertices=vertices)

    def body_to_sensor(self, index: int) -> NDArray[np.float64]:
        """Fixed mounting of USV ``index``'s LiDAR: sensor frame (x forward, y left, z up) to body frame."""
        lidar = self.config.usvs[index].lidar
        out = np.eye(4)
        out[:3, 3] = [lidar.mount_forward_m, 0.0, lidar.mount_height_m]
        return out

    def _soup(self, index: int, snap: Snapshot, center: NDArray[np.float64]) -> TriangleSoup:
        verts: list[NDArray[np.float64]] = []
        tris: list[NDArray[np.int64]] = []
        labels: list[NDArray[np.int32]] = []
        refl: list[NDArray[np.float32]] = []
        offset = 0

        def add(v: NDArray[np.float64], f: NDArray, label: int, reflectivity: float) -> None:
            nonlocal offset
            verts.append(v)
            tris.append(f.astype(np.int64) + offset)
            labels.append(np.full(f.shape[0], label, dtype=np.int32))
            refl.append(np.full(f.shape[0], reflectivity, dtype=np.float32))
            offset += v.shape[0]

        if self._land is not None:
            add(self._land.vertices, self._land.triangles, LAND, LAND_REFLECTIVITY)
        for k, (body, v) in enumerate(zip(self.layout.bodies, snap.vertices, strict=True)):
            f = body.mesh.triangles
            if k == index and body.head_triangles:
                f = f[: f.shape[0] - body.head_triangles]
            add(v, f, body.object_id, body.reflectivity)
        offsets, sea_triangles = self._sea[index]
        spacing = self.config.sea.grid_spacing_m
        xy = offsets + np.round(center[:2] / spacing) * spacing
        add(np.column_stack([xy, self.waves.height(xy, snap.t_s)]), sea_triangles, WATER, WATER_REFLECTIVITY)
        return TriangleSoup(
            vertices=np.concatenate(verts),
            triangles=np.concatenate(tris).astype(np.uint32),
            labels=np.concatenate(labels),
            reflectivity=np.concatenate(refl),
        )

    def scene_mesh(self, index: int, snap: Snapshot) -> o3d.t.geometry.TriangleMesh:
        """What USV ``index``'s LiDAR ray-casts at ``snap``, as one open3d mesh with a ``labels`` per triangle."""
        soup = self._soup(index, snap, snap.states[index].matrix[:3, 3])
        mesh = Mesh(soup.vertices, soup.triangles.astype(np.int64)).to_open3d()
        mesh.triangle["labels"] = o3d.core.Tensor.from_numpy(soup.labels)
        return mesh

    def true_pose(self, index: int, snap: Snapshot) -> Pose:
        """True pose of USV ``index`` in ``snap``."""
        state = snap.states[index]
        enu = state.matrix[:3, 3]
        lat, lon, alt = self.frame.to_wgs84(enu)
        return Pose(
            enu=(float(enu[0]), float(enu[1]), float(enu[2])),
            lat_deg=float(lat),
            lon_deg=float(lon),
            alt_m=float(alt),
            heading_deg=heading_from_yaw(state.yaw),
            pitch_deg=math.degrees(state.pitch),
            roll_deg=math.degrees(state.roll),
            velocity_enu=(float(state.velocity[0]), float(state.velocity[1]), float(state.velocity[2])),
        )

    def reported_pose(self, true: Pose, rng: np.random.Generator) -> Pose:
        """The GNSS/IMU pose a USV reports: the true one with white noise (see PoseNoiseConfig)."""
        noise = self.config.pose_noise
        enu = np.asarray(true.enu) + rng.normal(0.0, 1.0, 3) * [
            noise.position_sigma_m,
            noise.position_sigma_m,
            noise.altitude_sigma_m,
        ]
        lat, lon, alt = self.frame.to_wgs84(enu)
        velocity = np.asarray(true.velocity_enu) + rng.normal(0.0, noise.velocity_sigma_m_s, 3)
        return Pose(
            enu=(float(enu[0]), float(enu[1]), float(enu[2])),
            lat_deg=float(lat),
            lon_deg=float(lon),
            alt_m=float(alt),
            heading_deg=(true.heading_deg + float(rng.normal(0.0, noise.heading_sigma_deg))) % 360.0,
            pitch_deg=true.pitch_deg + float(rng.normal(0.0, noise.attitude_sigma_deg)),
            roll_deg=true.roll_deg + float(rng.normal(0.0, noise.attitude_sigma_deg)),
            velocity_enu=(float(velocity[0]), float(velocity[1]), float(velocity[2])),
        )

    def scan(self, index: int, snap: Snapshot) -> Scan:
        """One revolution of USV ``index``'s LiDAR at ``snap`` (motion during the revolution is not modelled)."""
        rng = self._rng(_SCAN, index, round(snap.t_s * 1000))
        lidar = self.lidars[index]
        true = self.true_pose(index, snap)
        sensor = snap.states[index].matrix @ self.body_to_sensor(index)
        rot, origin = sensor[:3, :3], sensor[:3, 3]
        dirs_sensor = lidar.directions(random_phase(lidar.config, rng))
        dirs_world = dirs_sensor[:, :1] * rot[:, 0] + dirs_sensor[:, 1:2] * rot[:, 1] + dirs_sensor[:, 2:3] * rot[:, 2]
        hits = cast(self._soup(index, snap, origin), origin, dirs_world, self.threads)
        cloud = lidar.returns(dirs_sensor, hits, rot[2, :].copy(), self.clutter, rng)
        return Scan(
            usv=self.config.usvs[index].name,
            usv_id=self.layout.bodies[index].object_id,
            t_s=snap.t_s,
            cloud=cloud,
            true_pose=true,
            reported_pose=self.reported_pose(true, rng),
            body_to_sensor=self.body_to_sensor(index),
            rays=lidar.rays_per_scan,
            beams=lidar.beams,
        )

    def truth(self, snap: Snapshot, scans: tuple[Scan, ...]) -> tuple[ObjectTruth, ...]:
        """Oriented box, velocity, WGS84 position and points per scan of every body at ``snap``."""
        out = []
        counts = {
            scan.usv: dict(zip(*np.unique(_labels(scan.cloud), return_counts=True), strict=True)) for scan in scans
        }
        for body, state, verts in zip(self.layout.bodies, snap.states, snap.vertices, strict=True):
            c, s = math.cos(state.yaw), math.sin(state.yaw)
            local = np.column_stack(
                [c * verts[:, 0] + s * verts[:, 1], -s * verts[:, 0] + c * verts[:, 1], verts[:, 2]]
            )
            lo, hi = local.min(axis=0), local.max(axis=0)
            mid = (lo + hi) / 2
            center = np.array([c * mid[0] - s * mid[1], s * mid[0] + c * mid[1], mid[2]])
            lat, lon, alt = self.frame.to_wgs84(center)
            out.append(
                ObjectTruth(
                    object_id=body.object_id,
                    kind=body.kind,
                    shape=body.shape,
                    center_enu=(float(center[0]), float(center[1]), float(center[2])),
                    size=(float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] - lo[2])),
                    heading_deg=heading_from_yaw(state.yaw),
                    velocity_enu=(float(state.velocity[0]), float(state.velocity[1]), float(state.velocity[2])),
                    center_wgs84=(float(lat), float(lon), float(alt)),
                    points={usv: int(per.get(body.object_id, 0)) for usv, per in counts.items()},
                )
            )
        return tuple(out)

    def pair(self, t_s: float, index: int = 0) -> ScanPair:
        """Both USVs' scans at ``t_s`` and the ground truth."""
        snap = self.snapshot(t_s)
        scans = (self.scan(0, snap), self.scan(1, snap))
        scene = self.config.scene
        return ScanPair(
            seed=self.seed,
            index=index,
            t_s=t_s,
            sea_state=self.config.sea.state.value,
            origin_wgs84=(scene.origin_lat_deg, scene.origin_lon_deg, scene.origin_alt_m),
            scans=scans,
            objects=self.truth(snap, scans),
        )


def _labels(cloud: PointCloud) -> NDArray[np.int32]:
    return cloud.labels if cloud.labels is not None else np.zeros(0, dtype=np.int32)
