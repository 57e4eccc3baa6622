"""Pose correction: partner offsets, ICP, FPFH + RANSAC, and the common frame."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from evaluation.usv_fusion.scoring import misalignment
from evaluation.usv_fusion.simdata import SimPair
from services.usv_fusion.config import FusionMode, PipelineConfig, RegistrationParams
from services.usv_fusion.frames import Placement, rigid2d, transform
from services.usv_fusion.pipeline import FusionPipeline
from services.usv_fusion.registration import fpfh_ransac, partner_correction, refine_icp, split_frames


def _placement(x: float, y: float) -> Placement:
    m = np.eye(4)
    m[:3, 3] = [x, y, 1.3]
    return Placement(sensor_to_local=m, position=np.array([x, y, 0.0]), heading_deg=0.0)


def test_partner_offsets_give_the_shift_of_view_b() -> None:
    a, b = _placement(0.0, 0.0), _placement(30.0, 5.0)
    error_b = np.array([0.8, -0.4])  # B's GNSS is off: its cloud sits 0.8 m east, 0.4 m south of the truth
    seen_b_in_a = np.array([30.0, 5.0]) - error_b  # A sees B where B really is
    seen_a_in_b = np.array([0.0, 0.0]) + error_b  # B's cloud shows A shifted by B's error
    for ab, ba in ((seen_b_in_a, seen_a_in_b), (seen_b_in_a, None), (None, seen_a_in_b)):
        c = partner_correction(ab, ba, a, b)
        assert np.allclose(c.matrix[:2, 3], -error_b) and c.source.startswith("partner")
    assert partner_correction(None, None, a, b).source == "none"


def test_common_frame_lies_halfway() -> None:
    correction = rigid2d(0.0, 1.0, -2.0)
    to_a, to_b = split_frames(correction)
    assert np.allclose(to_a[:2, 3], [-0.5, 1.0]) and np.allclose(to_b[:2, 3], [0.5, -1.0])
    turn = rigid2d(math.radians(1.0), 0.4, 0.2, about=np.array([30.0, 5.0, 0.0]))
    to_a, to_b = split_frames(turn)
    assert np.allclose(to_b @ to_b, turn) and np.allclose(to_a @ turn, to_b)
    assert math.isclose(math.degrees(math.atan2(to_b[1, 0], to_b[0, 0])), 0.5)


def _structure() -> np.ndarray:
    rng = np.random.default_rng(3)
    parts = [
        rng.uniform([x, y, 0.2], [x + w, y + 1.0, 3.0], (150, 3))
        for x, y, w in ((10, 5, 8), (-20, 30, 4), (40, -25, 15), (5, -40, 3))
    ]
    return np.concatenate(parts)


def test_icp_recovers_a_small_yaw_and_shift() -> None:
    target = _structure()
    about = np.array([0.0, 0.0, 1.3])
    moved = transform(target, rigid2d(math.radians(0.6), 0.4, -0.3, about=about))
    fix = refine_icp(moved, target, about, RegistrationParams())
    assert fix is not None
    assert np.sqrt(((transform(moved, fix) - target) ** 2).sum(axis=1).mean()) < 0.1


def test_icp_refuses_what_does_not_help() -> None:
    target = _structure()
    assert refine_icp(target[:20], target, np.zeros(3), RegistrationParams()) is None  # too few points


def test_fpfh_ransac_finds_a_large_offset() -> None:
    target = _structure()
    about = np.array([0.0, 0.0, 1.3])
    moved = transform(target, rigid2d(math.radians(4.0), 3.0, -2.0, about=about))
    fix = fpfh_ransac(moved, target, about, RegistrationParams())
    assert fix is not None
    assert np.sqrt(((transform(moved, fix) - target) ** 2).sum(axis=1).mean()) < 0.3


def test_partner_correction_reduces_the_misalignment(pairs: list[SimPair], truth_matcher: Callable) -> None:
    errors = {}
    for mode in (FusionMode.GNSS, FusionMode.PARTNER):
        config = PipelineConfig(mode=mode)
        errors[mode] = [
            misalignment(FusionPipeline(config, truth_matcher(s, config)).run(s.views, s.frame), s) for s in pairs
        ]
    assert np.nanmean(errors[FusionMode.PARTNER]) < 0.7 * np.nanmean(errors[FusionMode.GNSS])
