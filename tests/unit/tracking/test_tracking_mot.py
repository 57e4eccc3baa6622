"""Multi-object tracking: Kalman motion, ego-motion, ByteTrack association and stable ids."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from evaluation.tracking import synthetic
from services.tracking import identity
from services.tracking.boxes import ScoredBox
from services.tracking.egomotion import EgoMotion, EgoMotionConfig
from services.tracking.kalman import BoxKalman
from services.tracking.mot import ByteTracker, MotConfig, MotState, MultiObjectTracking


def test_kalman_learns_a_constant_velocity() -> None:
    kf = BoxKalman((10.0, 20.0, 30.0, 40.0))
    for t in range(1, 15):
        kf.predict()
        kf.update((10.0 + 3 * t, 20.0 - 2 * t, 30.0, 40.0))
    kf.predict()
    assert kf.box == pytest.approx((10.0 + 3 * 15, 20.0 - 2 * 15, 30.0, 40.0), abs=0.5)


def test_kalman_warp_moves_and_scales_the_state() -> None:
    kf = BoxKalman((10.0, 10.0, 20.0, 10.0))
    kf.warp(np.array([[2.0, 0.0, 5.0], [0.0, 2.0, -3.0]]))
    assert kf.box == pytest.approx((25.0, 17.0, 40.0, 20.0))


def test_ego_motion_recovers_a_camera_shift_despite_moving_objects() -> None:
    pose = iter([(0.0, 0.0, 1.0), (6.0, -4.0, 1.0)])
    seq = synthetic.render(
        [synthetic.MovingObject("vehicle", (40, 30), (100, 100), (-9.0, 5.0), hue=30)],
        width=320,
        height=240,
        n_frames=2,
        camera=lambda _t: next(pose),
    )
    ego = EgoMotion()
    boxes = [b for b in seq.boxes[1] if b is not None]
    assert len(boxes) == 2
    assert np.allclose(ego.estimate(seq.frames[0], [boxes[0]]), np.eye(2, 3))
    affine = ego.estimate(seq.frames[1], [boxes[1]])
    # The camera moved by (+6, -4): the ground moves by (-6, +4) in the image.
    assert affine[:, :2] == pytest.approx(np.eye(2), abs=0.01)
    assert affine[:, 2] == pytest.approx([-6.0, 4.0], abs=0.3)


def _id_switches(seq: synthetic.Sequence, ego: bool, seed: int) -> tuple[int, dict[int, set[int]]]:
    tracker = ByteTracker(MotConfig(ego_motion=EgoMotionConfig(enabled=ego)))
    rng = np.random.default_rng(seed)
    ids: dict[int, list[int]] = {oid: [] for oid in seq.boxes}
    for t, frame in enumerate(seq.frames):
        owners = [oid for oid in seq.boxes if seq.boxes[oid][t] is not None]
        dets = [
            ScoredBox(tuple(np.asarray(seq.boxes[oid][t]) + rng.normal(0, 1.0, 4)), seq.labels[oid], 0.9)
            for oid in owners
        ]
        for oid, track_id in zip(owners, tracker.update(dets, frame), strict=True):
            if track_id is not None:
                ids[oid].append(track_id)
    switches = sum(sum(a != b for a, b in itertools.pairwise(v)) for v in ids.values())
    return switches, {oid: set(v) for oid, v in ids.items()}


def test_ids_stay_the_same_through_a_crossing_seen_from_a_swaying_uav() -> None:
    seq = synthetic.crossing(n_frames=60, camera=synthetic.shaking_camera(amplitude=20.0))
    switches, ids = _id_switches(seq, ego=True, seed=1)
    assert switches == 0
    assert all(len(v) == 1 for v in ids.values())
    assert len(set.union(*ids.values())) == 3
    without, _ = _id_switches(seq, ego=False, seed=1)
    assert without > 0, "the scene must be hard enough that ego-motion compensation matters"


def test_new_tracks_get_an_id_once_confirmed_and_single_false_alarms_never_do() -> None:
    tracker = ByteTracker(MotConfig(ego_motion=EgoMotionConfig(enabled=False)))
    target = ScoredBox((10.0, 10.0, 20.0, 20.0), "person", 0.9)
    ghost = ScoredBox((100.0, 100.0, 20.0, 20.0), "person", 0.9)
    assert tracker.update([target, ghost]) == [None, None]
    first = tracker.update([target])[0]
    assert first is not None
    assert tracker.update([target]) == [first]
    assert [t.state for t in tracker.tracks] == [MotState.CONFIRMED]


def test_low_score_detections_keep_a_track_alive_but_do_not_start_one() -> None:
    tracker = ByteTracker(MotConfig(ego_motion=EgoMotionConfig(enabled=False)))
    ids = [tracker.update([ScoredBox((10.0 + 2 * t, 10.0, 20.0, 20.0), "person", 0.9)])[0] for t in range(3)]
    weak = [tracker.update([ScoredBox((16.0 + 2 * t, 10.0, 20.0, 20.0), "person", 0.3)])[0] for t in range(3)]
    assert weak == [ids[-1]] * 3
    assert tracker.update([ScoredBox((200.0, 10.0, 20.0, 20.0), "person", 0.3)]) == [None]
    assert tracker.update([ScoredBox((200.0, 10.0, 20.0, 20.0), "person", 0.3)]) == [None]


def test_a_lost_track_is_found_again_with_its_id_then_forgotten_after_max_lost_frames() -> None:
    tracker = ByteTracker(MotConfig(max_lost_frames=3, ego_motion=EgoMotionConfig(enabled=False)))
    det = ScoredBox((50.0, 50.0, 20.0, 20.0), "vehicle", 0.9)
    tracker.update([det])
    track_id = tracker.update([det])[0]
    for _ in range(2):
        assert tracker.update([]) == []
    assert tracker.tracks[0].state is MotState.LOST
    assert tracker.update([det]) == [track_id]
    for _ in range(4):
        tracker.update([])
    assert tracker.tracks == []
    tracker.update([det])
    assert tracker.update([det])[0] != track_id


def test_detections_of_another_label_do_not_take_over_a_track() -> None:
    tracker = ByteTracker(MotConfig(ego_motion=EgoMotionConfig(enabled=False)))
    box = (50.0, 50.0, 20.0, 20.0)
    tracker.update([ScoredBox(box, "vehicle", 0.9)])
    vehicle = tracker.update([ScoredBox(box, "vehicle", 0.9)])[0]
    tracker.update([ScoredBox(box, "person", 0.9)])
    person = tracker.update([ScoredBox(box, "person", 0.9)])[0]
    assert vehicle is not None and person is not None and person != vehicle


def test_cameras_have_their_own_tracks_and_ids() -> None:
    mot = MultiObjectTracking(MotConfig(confirm_hits=1, ego_motion=EgoMotionConfig(enabled=False)))
    det = ScoredBox((50.0, 50.0, 20.0, 20.0), "vehicle", 0.9)
    [a1] = mot.update("uav1/rgb", [det])
    [b1] = mot.update("mast1/rgb", [det])
    assert a1 is not None and b1 is not None and a1.startswith("uav1.rgb.") and b1.startswith("mast1.rgb.")
    assert a1.endswith("-m1") and b1.endswith("-m1") and a1 != b1
    a2, again = mot.update("uav1/rgb", [ScoredBox((150.0, 50.0, 20.0, 20.0), "vehicle", 0.9), det])
    assert again == a1 and a2 == a1[: -len("1")] + "2"
    mot.forget("uav1/rgb")
    [after] = mot.update("uav1/rgb", [det])
    assert after is not None and after.endswith("-m1") and after != a1  # a new epoch


def test_long_names_give_hashed_scopes_within_the_id_length() -> None:
    long_asset, long_camera = "a" * 64, "c" * 64
    prefix = identity.scope(long_asset, long_camera, identity.new_epoch())
    other = identity.scope(long_asset, "d" * 64, identity.new_epoch())
    assert len(identity.track_id(prefix, 10**9)) <= identity.MAX_ID
    assert prefix.split(".")[0] != other.split(".")[0]
    assert identity.scope("uav1", "rgb", "abc") == "uav1.rgb.abc"


def test_epochs_carry_the_start_second_and_differ_within_it() -> None:
    epochs = {identity.new_epoch(1_790_000_000.5) for _ in range(20)}
    assert len(epochs) == 20 and all(int(e[:-4], 36) == 1_790_000_000 for e in epochs)


def _ids_when_every_nth_frame_is_detected(n: int, frames_told: int) -> list[int | None]:
    """A 12 x 24 px walker moving 4 px a frame, detected on every ``n``-th frame only (a detector under load)."""
    tracker = ByteTracker(MotConfig(ego_motion=EgoMotionConfig(enabled=False)))
    out: list[int | None] = []
    for k in range(8):
        x = 100.0 + 4.0 * n * k
        out += tracker.update([ScoredBox((x, 50.0, 12.0, 24.0), "person", 0.9)], frames=frames_told)
    return out


def test_a_detector_that_skips_frames_still_confirms_and_keeps_one_id() -> None:
    """Told how many frames went by, the tracker confirms the walker and keeps its id; counting one frame per
    detected frame, every detection is too far from the last for a tentative track, and none is confirmed."""
    told = _ids_when_every_nth_frame_is_detected(5, frames_told=5)
    assert told[0] is None and all(i is not None for i in told[1:]) and len(set(told[1:])) == 1
    assert _ids_when_every_nth_frame_is_detected(5, frames_told=1) == [None] * 8


def test_a_gap_ages_a_lost_track_by_its_frames() -> None:
    """A lost track is forgotten after ``max_lost_frames`` camera frames, however few of them were detected."""
    tracker = ByteTracker(MotConfig(ego_motion=EgoMotionConfig(enabled=False), max_lost_frames=6, max_gap_frames=8))
    for _ in range(3):
        tracker.update([ScoredBox((10.0, 10.0, 20.0, 20.0), "vehicle", 0.9)])
    assert [t.state for t in tracker.tracks] == [MotState.CONFIRMED]
    tracker.update([], frames=4)
    assert [(t.state, t.lost_frames) for t in tracker.tracks] == [(MotState.LOST, 4)]
    tracker.update([], frames=4)
    assert tracker.tracks == []
