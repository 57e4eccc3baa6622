"""Single-object tracking sessions: start validation, following, several tracks, lost and re-acquired, stop."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from evaluation.tracking import synthetic
from services.tracking.boxes import Box, ScoredBox, iou
from services.tracking.frames import Frame
from services.tracking.single import (
    SingleTracking,
    SingleTrackingConfig,
    StartRefused,
    StopRefused,
    TrackUpdate,
)
from services.tracking.trackers import TrackerKind, TrackerModels
from shared.contracts.tracks import TrackState

TARGET = synthetic.MovingObject("vehicle", (30, 24), (25, 40), (2.0, 0.5), hue=110)
OTHER = synthetic.MovingObject("person", (16, 30), (130, 5), (-0.5, 0.3), hue=10)
SCENE = synthetic.render([TARGET, OTHER], n_frames=30)
EMPTY = synthetic.render([], n_frames=30)


def _session(config: SingleTrackingConfig | None = None, frames: int = 1) -> SingleTracking:
    session = SingleTracking(config)
    for t in range(frames):
        session.process_frame("cam", Frame(t, image=SCENE.frames[t]))
    return session


def _box(oid: int, t: int) -> Box:
    box = SCENE.boxes[oid][t]
    assert box is not None
    return box


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"camera": "nowhere"}, "unknown camera"),
        ({"box": (150, 10, 40, 40)}, "outside"),
        ({"box": (-30, 10, 20, 20)}, "outside"),
        ({"box": (10, 10, 0, 20)}, "empty"),
        ({"box": (10, 10, -10, 20)}, "negative"),
        ({"box": (math.nan, 10, 20, 20)}, "finite"),
        ({"kind": "SiamFC"}, "unknown tracker kind"),
        ({"kind": "GOTURN"}, "models.goturn"),
        ({"kind": "Nano"}, "models.nano_backbone"),
        ({"label": " "}, "label"),
        ({"frame_key": 99}, "not among the recent frames"),
    ],
)
def test_invalid_start_is_refused_and_changes_nothing(changes: dict, words: str) -> None:
    session = _session()
    existing = session.start(camera="cam", box=_box(2, 0), kind="KCF", label="person")
    request = {"camera": "cam", "box": _box(1, 0), "kind": "KCF", "label": "vehicle", "frame_key": 0}
    with pytest.raises(StartRefused, match=words) as info:
        session.start(**{**request, **changes})
    assert words in info.value.reason
    assert [t.track_id for t in session.tracks()] == [existing.track_id]
    assert session.known_cameras() == ["cam"]


def test_duplicate_track_id_and_too_many_tracks_are_refused() -> None:
    session = _session(SingleTrackingConfig(max_tracks_per_camera=1))
    session.start(camera="cam", box=_box(1, 0), kind="KCF", label="vehicle", track_id="t1")
    with pytest.raises(StartRefused, match="already in use"):
        session.start(camera="cam", box=_box(2, 0), kind="KCF", label="person", track_id="t1")
    with pytest.raises(StartRefused, match="most allowed"):
        session.start(camera="cam", box=_box(2, 0), kind="KCF", label="person")


def test_two_tracks_on_one_camera_follow_their_targets_until_stopped() -> None:
    session = _session()
    first = session.start(camera="cam", box=_box(1, 0), kind="KCF", label="vehicle")
    second = session.start(camera="cam", box=_box(2, 0), kind="MedianFlow", label="person")
    assert first.state is TrackState.STARTED and first.box == _box(1, 0)
    assert first.track_id != second.track_id
    for t in range(1, 15):
        updates = {u.track_id: u for u in session.process_frame("cam", Frame(t, image=SCENE.frames[t]))}
        assert updates[first.track_id].state is TrackState.TRACKING
        assert updates[first.track_id].frame_key == t
        assert iou(updates[first.track_id].box or (0, 0, 0, 0), _box(1, t)) > 0.5
        assert iou(updates[second.track_id].box or (0, 0, 0, 0), _box(2, t)) > 0.5
    stopped = session.stop(first.track_id, camera="cam")
    assert stopped.state is TrackState.STOPPED and stopped.box is None and stopped.reason == "stopped"
    after = session.process_frame("cam", Frame(15, image=SCENE.frames[15]))
    assert [u.track_id for u in after] == [second.track_id]
    with pytest.raises(StopRefused):
        session.stop(first.track_id)
    with pytest.raises(StopRefused, match="on camera 'other'"):
        session.stop(second.track_id, camera="other")


def test_frames_of_another_camera_do_not_move_a_track() -> None:
    session = _session()
    session.start(camera="cam", box=_box(1, 0), kind="KCF", label="vehicle")
    assert session.process_frame("cam2", Frame(1, image=SCENE.frames[1])) == []
    assert sorted(session.known_cameras()) == ["cam", "cam2"]


def test_start_on_an_older_frame_catches_up_to_the_latest() -> None:
    session = _session(frames=8)
    update = session.start(camera="cam", box=_box(1, 2), kind="KCF", label="vehicle", frame_key=2)
    assert update.state is TrackState.STARTED
    assert update.frame_key == 7
    assert iou(update.box or (0, 0, 0, 0), _box(1, 7)) > 0.5


def test_frames_can_arrive_as_jpeg_and_are_decoded_once_tracks_exist() -> None:
    import cv2

    session = SingleTracking()
    ok, jpeg = cv2.imencode(".jpg", SCENE.frames[0], [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert ok
    frame = Frame(0, jpeg=jpeg.tobytes(), size=(160, 120))
    session.process_frame("cam", frame)
    update = session.start(camera="cam", box=_box(1, 0), kind="KCF", label="vehicle")
    assert update.box == _box(1, 0)


def _vanishing(first_gone: int, back: int) -> Iterator[tuple[int, np.ndarray]]:
    for t in range(len(SCENE.frames)):
        yield t, EMPTY.frames[t] if first_gone <= t < back else SCENE.frames[t]


@pytest.mark.parametrize("kind", ["KCF", "CSRT", "MOSSE"])
def test_target_that_vanishes_is_lost_then_reacquired_from_a_matching_detection(kind: str) -> None:
    session = SingleTracking()
    track = None
    states: list[TrackState] = []
    reacquired: list[TrackUpdate] = []
    for t, image in _vanishing(8, 14):
        updates = session.process_frame("cam", Frame(t, image=image))
        if track is None:
            track = session.start(camera="cam", box=_box(1, 0), kind=kind, label="vehicle")
            continue
        states.append(updates[0].state)
        if t == 12:
            # A detection of the right label where the target was, but it is not there: no match.
            assert session.reacquire("cam", t, [ScoredBox(_box(1, 8), "vehicle", 0.9)]) == []
        if t == 16:
            wrong = [ScoredBox(_box(1, t), "person", 0.9), ScoredBox(_box(2, t), "vehicle", 0.9)]
            assert session.reacquire("cam", t, wrong) == []
            reacquired = session.reacquire("cam", t - 1, [*wrong, ScoredBox(_box(1, t - 1), "vehicle", 0.8)])
    assert track is not None
    assert TrackState.LOST in states[6:10]
    assert all(s is TrackState.TRACKING for s in states[:6])
    assert len(reacquired) == 1 and reacquired[0].state is TrackState.REACQUIRED
    assert reacquired[0].frame_key == 16, "re-acquired on frame 15, then caught up to the latest"
    assert iou(reacquired[0].box or (0, 0, 0, 0), _box(1, 16)) > 0.5
    assert all(s is TrackState.TRACKING for s in states[-10:])


class _ScriptedTracker:
    """A stand-in tracker that answers a scripted list of results."""

    def __init__(self, answers: list[tuple[bool, Box, float | None]]) -> None:
        self.answers = list(answers)

    def init(self, frame: np.ndarray, box: Box) -> None:
        self.start = box

    def update(self, frame: np.ndarray) -> tuple[bool, Box, float | None]:
        return self.answers.pop(0)


@pytest.mark.parametrize(
    ("answer", "reason"),
    [
        ((False, (0, 0, 0, 0), None), "tracker failure"),
        ((True, (40, 40, 30, 24), 0.1), "confidence"),
        ((True, (150, 40, 30, 24), None), "left the frame"),
        ((True, (100, 40, 30, 24), None), "implausible jump"),
        ((True, (25, 40, 60, 48), None), "implausible size change"),
    ],
)
def test_implausible_tracker_answers_mark_the_track_lost(answer: tuple, reason: str) -> None:
    def factory(kind: TrackerKind, models: TrackerModels) -> _ScriptedTracker:
        return _ScriptedTracker([(True, (27, 40, 30, 24), 0.9), answer])

    session = SingleTracking(factory=factory)
    session.process_frame("cam", Frame(0, image=SCENE.frames[0]))
    session.start(camera="cam", box=(25, 40, 30, 24), kind="DaSiamRPN", label="vehicle")
    first = session.process_frame("cam", Frame(1, image=SCENE.frames[1]))[0]
    assert first.state is TrackState.TRACKING and first.confidence == 0.9
    lost = session.process_frame("cam", Frame(2, image=SCENE.frames[2]))[0]
    assert lost.state is TrackState.LOST and lost.box is None
    assert reason in (lost.reason or "")


def test_drift_onto_the_background_is_caught_by_the_appearance_check() -> None:
    def factory(kind: TrackerKind, models: TrackerModels) -> _ScriptedTracker:
        return _ScriptedTracker([(True, _box(1, 0), None)] * 4)

    session = SingleTracking(SingleTrackingConfig(appearance_every=2), factory=factory)
    session.process_frame("cam", Frame(0, image=SCENE.frames[0]))
    session.start(camera="cam", box=_box(1, 0), kind="KCF", label="vehicle")
    kept = session.process_frame("cam", Frame(1, image=SCENE.frames[0]))
    kept += session.process_frame("cam", Frame(2, image=SCENE.frames[0]))
    assert [u.state for u in kept] == [TrackState.TRACKING, TrackState.TRACKING]
    # The target is gone but the tracker keeps answering the same place: only the ground is there.
    drifted = session.process_frame("cam", Frame(3, image=EMPTY.frames[0]))
    drifted += session.process_frame("cam", Frame(4, image=EMPTY.frames[0]))
    assert drifted[0].state is TrackState.TRACKING
    assert drifted[1].state is TrackState.LOST and "appearance changed" in (drifted[1].reason or "")


def test_a_track_lost_for_too_long_ends() -> None:
    def factory(kind: TrackerKind, models: TrackerModels) -> _ScriptedTracker:
        return _ScriptedTracker([(False, (0, 0, 0, 0), None)])

    session = SingleTracking(SingleTrackingConfig(lost_timeout_frames=3), factory=factory)
    session.process_frame("cam", Frame(0, image=SCENE.frames[0]))
    session.start(camera="cam", box=_box(1, 0), kind="KCF", label="vehicle")
    states = [session.process_frame("cam", Frame(t, image=EMPTY.frames[t]))[0].state for t in range(1, 6)]
    assert states == [TrackState.LOST, TrackState.LOST, TrackState.LOST, TrackState.LOST, TrackState.STOPPED]
    assert session.tracks() == []
    assert session.process_frame("cam", Frame(6, image=EMPTY.frames[6])) == []
