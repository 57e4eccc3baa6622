"""Multi-beam rotating LiDAR: ray pattern, ray casting with open3d, and the return model (noise, dropout, clutter)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from services.sim.harbour.config import LidarConfig
from services.sim.harbour.labels import WATER
from shared.pointcloud import PointCloud

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class TriangleSoup:
    """All triangles of one ray-casting scene with a label and a reflectivity per triangle."""

    vertices: NDArray[np.float64]
    triangles: NDArray[np.uint32]
    labels: NDArray[np.int32]
    reflectivity: NDArray[np.float32]


@dataclass(frozen=True)
class Hits:
    """First hits of a scan's rays: distance (inf when none), triangle label, reflectivity, |cos incidence|."""

    distance: NDArray[np.float32]
    labels: NDArray[np.int32]
    reflectivity: NDArray[np.float32]
    cos_incidence: NDArray[np.float32]


@dataclass(frozen=True)
class Clutter:
    """How the water surface returns: the fraction of water hits that return and their height sigma."""

    fraction: float
    elevation_sigma_m: float


class Lidar:
    """Beam layout and return model of one LiDAR; rays fire azimuth by azimuth, all beams at each azimuth."""

    def __init__(self, config: LidarConfig) -> None:
        self.config = config
        self.elevations = np.radians(np.asarray(config.angles_deg(), dtype=np.float64))
        self.n_azimuth = max(1, round(360.0 / config.azimuth_resolution_deg))

    @property
    def beams(self) -> int:
        """Number of beams (vertical channels)."""
        return int(self.elevations.size)

    @property
    def rays_per_scan(self) -> int:
        """Rays fired in one revolution."""
        return self.beams * self.n_azimuth

    def directions(self, phase_deg: float) -> NDArray[np.float64]:
        """Unit ray directions (rays_per_scan, 3) in the sensor frame (x forward, y left, z up)."""
        az = np.radians(phase_deg + np.arange(self.n_azimuth) * (360.0 / self.n_azimuth))
        cos_e, sin_e = np.cos(self.elevations), np.sin(self.elevations)
        dirs = np.empty((self.n_azimuth, self.beams, 3))
        dirs[:, :, 0] = np.cos(az)[:, None] * cos_e[None, :]
        dirs[:, :, 1] = np.sin(az)[:, None] * cos_e[None, :]
        dirs[:, :, 2] = sin_e[None, :]
        return dirs.reshape(-1, 3)

    def returns(
        self,
        directions: NDArray[np.float64],
        hits: Hits,
        up_in_sensor: NDArray[np.float64],
        clutter: Clutter,
        rng: np.random.Generator,
    ) -> PointCloud:
        """Points (sensor frame) from the first hits: range limits, detectability, dropout, clutter and noise."""
        cfg = self.config
        dist = hits.distance.astype(np.float64)
        n = dist.size
        valid = np.isfinite(dist) & (dist >= cfg.min_range_m) & (dist <= cfg.max_range_m)
        water = hits.labels == WATER
        power = hits.reflectivity * hits.cos_incidence * (cfg.max_range_m / np.maximum(dist, 1e-3)) ** 2
        detectable = np.where(water, rng.uniform(size=n) < clutter.fraction, power >= cfg.min_return)
        keep = valid & detectable & (rng.uniform(size=n) >= cfg.dropout)
        idx = np.flatnonzero(keep)
        rng_noisy = dist[idx] + rng.normal(0.0, cfg.range_noise_m, idx.size)
        xyz = directions[idx] * rng_noisy[:, None]
        is_water = water[idx]
        lift = np.where(is_water, rng.normal(0.0, clutter.elevation_sigma_m, idx.size), 0.0)
        xyz += lift[:, None] * up_in_sensor[None, :]
        base = hits.reflectivity[idx] * (0.3 + 0.7 * hits.cos_incidence[idx])
        intensity = np.clip(base + rng.normal(0.0, cfg.intensity_noise, idx.size), 0.0, 1.0)
        return PointCloud(xyz=xyz.astype(np.float32), intensity=intensity.astype(np.float32), labels=hits.labels[idx])


def cast(soup: TriangleSoup, origin: NDArray[np.float64], directions: NDArray[np.float64], threads: int) -> Hits:
    """Cast rays from ``origin`` (3,) along world ``directions`` (N, 3) into ``soup`` with open3d/Embree.

    Coordinates are shifted to the ray origin before the float32 conversion, to keep centimetre precision.
    """
    scene = o3d.t.geometry.RaycastingScene(nthreads=threads)
    local = (soup.vertices - origin).astype(np.float32)
    scene.add_triangles(o3d.core.Tensor.from_numpy(local), o3d.core.Tensor.from_numpy(soup.triangles))
    rays = np.zeros((directions.shape[0], 6), dtype=np.float32)
    rays[:, 3:] = directions
    answer = scene.cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=threads)
    distance = answer["t_hit"].numpy()
    hit = np.isfinite(distance)
    prim = answer["primitive_ids"].numpy()
    prim_safe = np.where(hit, prim, 0).astype(np.int64)
    normals = answer["primitive_normals"].numpy()
    cos_inc = np.abs(np.einsum("ij,ij->i", normals, rays[:, 3:]))
    labels = np.where(hit, soup.labels[prim_safe], WATER).astype(np.int32)
    refl = np.where(hit, soup.reflectivity[prim_safe], 0.0).astype(np.float32)
    return Hits(distance=distance, labels=labels, reflectivity=refl, cos_incidence=cos_inc.astype(np.float32))


def random_phase(config: LidarConfig, rng: np.random.Generator) -> float:
    """Azimuth (deg) of the first firing: the rotor is not synchronised with the scan boundary."""
    return float(rng.uniform(0.0, config.azimuth_resolution_deg))
