"""Typed configuration of the USV fusion: the pipeline's thresholds and the service's groups (``INUS_USV_FUSION_``)."""

from __future__ import annotations

import logging
from enum import StrEnum
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from shared.staleness import budget_field

logger = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MODEL = REPO_ROOT / "models" / "usv_fusion" / "mgnn_danet_k2.onnx"


class FusionMode(StrEnum):
    """How the two views are brought into one frame (``single_*``: one view alone, no fusion)."""

    PARTNER = "partner"
    """Ours: the partner USV found by MGNN-DANet in each view corrects the other view's pose (+ ICP)."""
    GNSS = "gnss"
    """Both views under their reported GNSS/IMU poses only."""
    GNSS_ICP = "gnss_icp"
    """Reported poses refined by ICP, without the partner match."""
    FPFH_RANSAC = "fpfh_ransac"
    """View B registered onto view A by FPFH features + RANSAC (open3d), then ICP."""
    SINGLE_A = "single_a"
    """The first USV's view alone."""
    SINGLE_B = "single_b"
    """The second USV's view alone."""


class ClusterMethod(StrEnum):
    """Clustering of the (fused or single) cloud into obstacles."""

    BEV = "bev"
    """Ours: Euclidean clustering in the horizontal plane with a range-adaptive radius."""
    EUCLIDEAN = "euclidean"
    """ECANR-like: 3D KD-tree Euclidean clustering with a range-adaptive radius."""
    DBSCAN = "dbscan"
    """PDBS-like: density-based DBSCAN (open3d)."""
    GRAPH = "graph"
    """GC-like: minimum spanning tree of a k-NN graph, inconsistent edges cut."""
    MEANSHIFT = "meanshift"
    """KDEC-like: kernel-density modes found by mean shift (flat kernel)."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class HullBox(_Model):
    """The own hull, cabin and mast in the sensor frame: points inside are removed."""

    x_m: tuple[float, float] = Field((-2.6, 2.6), title="Forward extent of the own-hull box (m)")
    y_m: tuple[float, float] = Field((-1.4, 1.4), title="Port extent of the own-hull box (m)")
    z_m: tuple[float, float] = Field((-2.5, 0.4), title="Vertical extent of the own-hull box (m)")


class SeaFilter(_Model):
    """Sea-surface removal: points below an adaptive height above the water are dropped."""

    min_margin_m: float = Field(0.1, ge=0, title="Least height above the water level kept (m)")
    base_m: float = Field(0.08, ge=0, title="Constant part of the adaptive height (m)")
    trough_gain: float = Field(0.6, ge=0, title="Gain on the depth of the wave troughs (5th percentile)")
    sample_range_m: tuple[float, float] = Field((2.0, 20.0), title="Ranges whose low points estimate the sea (m)")
    max_range_m: float = Field(120.0, gt=0, title="Points farther than this are dropped (m)")


class ClusterParams(_Model):
    """Parameters of the clustering methods."""

    radius_m: float = Field(1.0, gt=0, title="Neighbour radius at the sensor (m)")
    radius_per_m: float = Field(0.015, ge=0, title="Radius growth per metre of range")
    neighbours: int = Field(8, ge=1, title="Nearest cells examined for links")
    radial_stretch: float = Field(2.0, ge=1, title="Ours: distances along the line of sight count 1/this")
    elevated_m: float = Field(1.5, ge=0, title="A cluster starting this high above the water is a fragment (m)")
    elevated_join_m: float = Field(12.0, ge=0, title="Farthest a fragment joins its nearest cluster (m)")
    min_points: int = Field(3, ge=1, title="Fewest points in a cluster (every method)")


class BaselineParams(_Model):
    """Parameters of the baseline clustering methods: for each, the best (lowest miss-detection plus false-alarm
    rate) of a small grid on the development seeds 800000-800029 (see docs/usv_fusion.md)."""

    euclid_radius_m: float = Field(3.0, gt=0, title="ECANR-like: neighbour radius at the sensor (m)")
    euclid_radius_per_m: float = Field(0.06, ge=0, title="ECANR-like: radius growth per metre of range")
    dbscan_eps_m: float = Field(6.0, gt=0, title="DBSCAN neighbourhood radius (m)")
    dbscan_min_points: int = Field(2, ge=1, title="DBSCAN core-point neighbours")
    graph_k: int = Field(24, ge=2, title="Neighbours per point in the MST graph")
    graph_max_edge_m: float = Field(4.5, gt=0, title="MST edges longer than this are always cut (m)")
    graph_inconsistency: float = Field(
        10.0, gt=1, title="MST edge cut when longer than this times its neighbours' mean"
    )
    meanshift_bandwidth_m: float = Field(8.0, gt=0, title="Mean-shift flat kernel radius (m)")
    meanshift_iterations: int = Field(15, ge=1, title="Mean-shift iterations")


class MatchParams(_Model):
    """Finding the partner USV among the suspected targets."""

    gate_m: float = Field(6.0, gt=0, title="Partner search radius around its GNSS position (m)")
    gate_per_m: float = Field(0.02, ge=0, title="Search radius growth per metre of distance")
    min_score: float = Field(0.3, ge=0, le=1, title="Least partner score to accept a match")
    centre_bias_m: float = Field(
        0.45, ge=0, title="Distance from the visible points' centre to the hull reference point, away from the observer"
    )


class RegistrationParams(_Model):
    """ICP refinement and the FPFH + RANSAC baseline."""

    icp: bool = Field(True, title="Refine the pose correction by ICP")
    icp_max_distance_m: float = Field(1.0, gt=0, title="ICP correspondence distance (m)")
    icp_iterations: int = Field(10, ge=1, title="ICP iterations")
    icp_voxel_m: float = Field(0.5, gt=0, title="Voxel size the clouds are thinned to before ICP (m)")
    icp_min_fitness: float = Field(0.3, ge=0, le=1, title="Least ICP fitness (share of points paired) to accept")
    icp_min_points: int = Field(60, ge=3, title="Fewest shared-object points in each view to run ICP")
    icp_max_shift_m: float = Field(1.5, ge=0, title="Largest ICP translation accepted (m)")
    icp_max_yaw_deg: float = Field(1.5, ge=0, title="Largest ICP rotation accepted (deg)")
    voxel_m: float = Field(0.5, gt=0, title="Voxel size for FPFH features (m)")
    ransac_distance_m: float = Field(1.0, gt=0, title="RANSAC inlier distance (m)")
    ransac_iterations: int = Field(20000, ge=100, title="RANSAC iterations")


class DetectionParams(_Model):
    """Turning fused clusters into obstacles."""

    min_points: int = Field(3, ge=1, title="Fewest points of an obstacle")
    min_obstacle_prob: float = Field(0.7, ge=0, le=1, title="Least obstacle probability to report")
    seen_by_min_points: int = Field(2, ge=1, title="Points a USV must contribute to be listed in seen_by")
    max_size_m: float = Field(120.0, gt=0, title="Clusters longer than this are land (m)")
    usv_clearance_m: float = Field(
        3.0, ge=0, title="A cluster centred this close to a USV of the pair is that USV or sea clutter around it (m)"
    )


class PipelineConfig(_Model):
    """Everything the pipeline needs besides the model."""

    mode: FusionMode = Field(FusionMode.PARTNER, title="How the views are fused")
    cluster: ClusterMethod = Field(ClusterMethod.BEV, title="Clustering of the fused cloud")
    hull: HullBox = Field(default_factory=HullBox, title="Own-hull removal")
    sea: SeaFilter = Field(default_factory=SeaFilter, title="Sea-surface removal")
    clustering: ClusterParams = Field(default_factory=ClusterParams, title="Clustering parameters (ours)")
    baselines: BaselineParams = Field(default_factory=BaselineParams, title="Baseline clustering parameters")
    matching: MatchParams = Field(default_factory=MatchParams, title="Partner matching")
    registration: RegistrationParams = Field(default_factory=RegistrationParams, title="Registration")
    detection: DetectionParams = Field(default_factory=DetectionParams, title="Obstacle reporting")


class FusionSettings(BaseSettings):
    """What one usv_fusion instance serves (environment prefix ``INUS_USV_FUSION_``, nested with ``__``)."""

    model_config = SettingsConfigDict(
        env_prefix="INUS_USV_FUSION_", env_nested_delimiter="__", extra="forbid", populate_by_name=True
    )

    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (presence topic)")
    staleness_budget_s: float = budget_field(5.0, "LiDAR scans")
    groups: dict[str, tuple[str, str]] = Field(
        default_factory=lambda: {"harbour": ("usv_a", "usv_b")},
        title='USV pairs fused, by group name (JSON: {"harbour": ["usv_a", "usv_b"]})',
    )
    pair_tolerance_s: float = Field(0.05, gt=0, le=5, title="Largest capture-time difference of a scan pair (s)")
    max_pending: int = Field(8, ge=1, le=1000, title="Scans kept per USV while waiting for the partner's")
    model_path: Path = Field(DEFAULT_MODEL, title="MGNN-DANet ONNX model")
    threads: int = Field(1, ge=1, le=64, title="onnxruntime intra-op threads")
    pipeline: PipelineConfig = Field(default_factory=PipelineConfig, title="Pipeline parameters")

    @model_validator(mode="after")
    def _check(self) -> FusionSettings:
        if not self.groups:
            raise ValueError("at least one USV group is needed")
        seen: dict[str, str] = {}
        for group, usvs in self.groups.items():
            if usvs[0] == usvs[1]:
                raise ValueError(f"group {group!r} pairs {usvs[0]!r} with itself")
            for usv in usvs:
                if usv in seen:
                    raise ValueError(f"USV {usv!r} is in groups {seen[usv]!r} and {group!r}")
                seen[usv] = group
        return self

    def group_of(self, usv: str) -> tuple[str, tuple[str, str]] | None:
        """The group a USV belongs to, and its pair."""
        for group, usvs in self.groups.items():
            if usv in usvs:
                return group, usvs
        return None
