"""Bringing view B into view A's frame: partner-USV offsets, ICP refinement, and the FPFH + RANSAC baseline.

Every correction is a horizontal rigid motion (yaw about the vertical and a shift): the LiDARs' roll and
pitch come from the IMU, good to 0.1 deg, while GNSS positions (0.5 m) and headings (0.5 deg) are what
needs correcting.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from services.usv_fusion.config import RegistrationParams
from services.usv_fusion.frames import FloatArray, Placement, rigid2d

logger = logging.getLogger(__name__)

_REG = o3d.pipelines.registration
o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)


@dataclass(frozen=True)
class Correction:
    """A correction of view B's placement (4x4, local frame) and how it was found."""

    matrix: FloatArray
    source: str
    """``none``, ``partner_a``, ``partner_b``, ``partner_both``, ``fpfh_ransac``."""
    icp: bool = False

    @property
    def yaw_deg(self) -> float:
        """Its rotation about the vertical (deg)."""
        return math.degrees(math.atan2(self.matrix[1, 0], self.matrix[0, 0]))


IDENTITY = Correction(np.eye(4), "none")


def partner_correction(
    seen_b_in_a: NDArray[np.float64] | None,
    seen_a_in_b: NDArray[np.float64] | None,
    place_a: Placement,
    place_b: Placement,
) -> Correction:
    """The shift moving view B onto view A from where each USV sees the other.

    USV A sees B at ``seen_b_in_a`` while B's GNSS says ``place_b.position``: B's cloud must move by the
    difference. USV B sees A at ``seen_a_in_b`` (in B's frame) while A's GNSS says ``place_a.position``: B's
    cloud must move by that difference too. With both, their mean is taken.
    """
    shifts = []
    if seen_b_in_a is not None:
        shifts.append(seen_b_in_a[:2] - place_b.position[:2])
    if seen_a_in_b is not None:
        shifts.append(place_a.position[:2] - seen_a_in_b[:2])
    if not shifts:
        return IDENTITY
    shift = np.mean(shifts, axis=0)
    source = "partner_both" if len(shifts) == 2 else ("partner_a" if seen_b_in_a is not None else "partner_b")
    return Correction(rigid2d(0.0, float(shift[0]), float(shift[1])), source)


def _cloud(xyz: NDArray[np.float64]) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(xyz, dtype=np.float64)))


def planar(matrix: FloatArray, about: FloatArray) -> FloatArray:
    """The yaw-and-shift part of a 4x4 rigid transform, as a rotation about ``about`` (xy) and a shift."""
    yaw = math.atan2(matrix[1, 0], matrix[0, 0])
    shift = matrix[:2, :2] @ about[:2] + matrix[:2, 3] - about[:2]
    return rigid2d(yaw, float(shift[0]), float(shift[1]), about=about)


def _agreement(src: NDArray[np.float64], tree: cKDTree, matrix: FloatArray, max_distance: float) -> tuple[float, float]:
    """Share of source points with a target point within ``max_distance`` after ``matrix``, and their RMS distance."""
    moved = src @ matrix[:3, :3].T + matrix[:3, 3]
    dist, _ = tree.query(moved, distance_upper_bound=max_distance)
    paired = np.isfinite(dist)
    if not paired.any():
        return 0.0, float("inf")
    return float(paired.mean()), float(np.sqrt(np.mean(dist[paired] ** 2)))


def refine_icp(
    source: NDArray[np.float64], target: NDArray[np.float64], about: FloatArray, params: RegistrationParams
) -> FloatArray | None:
    """A small yaw-and-shift ICP correction of ``source`` onto ``target``, or None where it does not help.

    Both clouds are thinned to one point per ``icp_voxel_m`` voxel. Accepted only when enough points pair
    up, the paired points end closer than before, and the motion stays within the GNSS/compass error bounds.
    """
    if len(source) < params.icp_min_points or len(target) < params.icp_min_points:
        return None
    src = _cloud(source).voxel_down_sample(params.icp_voxel_m)
    dst = _cloud(target).voxel_down_sample(params.icp_voxel_m)
    src_xyz = np.asarray(src.points)
    tree = cKDTree(np.asarray(dst.points))
    before = _agreement(src_xyz, tree, np.eye(4), params.icp_max_distance_m)
    result = _REG.registration_icp(
        src,
        dst,
        params.icp_max_distance_m,
        np.eye(4),
        _REG.TransformationEstimationPointToPoint(),
        _REG.ICPConvergenceCriteria(max_iteration=params.icp_iterations),
    )
    matrix = planar(np.asarray(result.transformation), about)
    after = _agreement(src_xyz, tree, matrix, params.icp_max_distance_m)
    shift = float(np.hypot(*(matrix[:2, :2] @ about[:2] + matrix[:2, 3] - about[:2])))
    yaw = abs(math.degrees(math.atan2(matrix[1, 0], matrix[0, 0])))
    helps = after[0] >= params.icp_min_fitness and after[0] >= before[0] and (before[0] == 0 or after[1] < before[1])
    if not helps or shift > params.icp_max_shift_m or yaw > params.icp_max_yaw_deg:
        return None
    return matrix


def fpfh_ransac(
    source: NDArray[np.float64], target: NDArray[np.float64], about: FloatArray, params: RegistrationParams
) -> FloatArray | None:
    """Global registration of ``source`` onto ``target``: FPFH features, RANSAC on their matches, then ICP.

    Returns None when too few points or no plausible transform (within 10 m and 10 deg) is found.
    """
    voxel = params.voxel_m
    clouds = []
    features = []
    for xyz in (source, target):
        cloud = _cloud(xyz).voxel_down_sample(voxel)
        if len(cloud.points) < 10:
            return None
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * voxel, max_nn=30))
        search = o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100)
        features.append(_REG.compute_fpfh_feature(cloud, search))  # type: ignore[call-arg]
        clouds.append(cloud)
    result = _REG.registration_ransac_based_on_feature_matching(
        clouds[0],
        clouds[1],
        features[0],
        features[1],
        True,
        params.ransac_distance_m,
        _REG.TransformationEstimationPointToPoint(False),
        3,
        [
            _REG.CorrespondenceCheckerBasedOnEdgeLength(0.9),
            _REG.CorrespondenceCheckerBasedOnDistance(params.ransac_distance_m),
        ],
        _REG.RANSACConvergenceCriteria(params.ransac_iterations, 0.999),
    )
    if result.fitness == 0:
        return None
    matrix = planar(np.asarray(result.transformation), about)
    refined = _REG.registration_icp(
        _cloud(source),
        _cloud(target),
        params.icp_max_distance_m,
        matrix,
        _REG.TransformationEstimationPointToPoint(),
        _REG.ICPConvergenceCriteria(max_iteration=params.icp_iterations),
    )
    matrix = planar(np.asarray(refined.transformation), about)
    shift = float(np.hypot(*(matrix[:2, :2] @ about[:2] + matrix[:2, 3] - about[:2])))
    if shift > 10.0 or abs(math.degrees(math.atan2(matrix[1, 0], matrix[0, 0]))) > 10.0:
        return None
    return matrix


def split_frames(correction: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Transforms for view A and view B into the common frame halfway between their two GNSS/compass frames.

    ``correction`` C moves view B into view A's frame, which carries A's GNSS and compass errors. With H the
    half of C (half its yaw, and the shift that applied twice gives C's), A goes through H^-1 and B through
    H^-1 C = H: the common frame then carries the mean of the two USVs' errors (1/sqrt(2) of either).
    """
    yaw = math.atan2(correction[1, 0], correction[0, 0]) / 2
    c, s = math.cos(yaw), math.sin(yaw)
    half = np.eye(4)
    half[:2, :2] = [[c, -s], [s, c]]
    half[:2, 3] = np.linalg.solve(np.eye(2) + half[:2, :2], correction[:2, 3])
    return np.asarray(np.linalg.inv(half), dtype=np.float64), half
