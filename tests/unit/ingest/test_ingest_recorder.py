"""The recorder: segments cut at keyframes with their KLV, retention, a full or slow disk, clips cut back out."""

from __future__ import annotations

import errno
import io
import itertools
import threading
import time
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path
from typing import BinaryIO

import av
import pytest

from services.ingest.assets import RecordingConfig
from services.ingest.recorder.disk import DiskSpace
from services.ingest.recorder.files import CameraFolder, SegmentFile, resolve
from services.ingest.recorder.holds import EventHolds
from services.ingest.recorder.recorder import CameraRecorder
from services.ingest.recorder.retention import RetentionRule, to_remove
from services.ingest.recorder.segmenter import open_file
from shared.contracts.recordings import RecordingSegment, RecordingState, SegmentChange
from shared.media.clips import ClipSegment, write_clip
from shared.media.mpegts import TsReader
from shared.protocols.klv_stream import KlvStreamReader
from tests.unit.ingest.recording_media import T0, feed, stream

ROOMY = DiskSpace(total=100 * 2**30, free=60 * 2**30)


def wait_for(check: Callable[[], bool], timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if check():
            return True
        time.sleep(0.05)
    return check()


def recorder(
    tmp_path: Path,
    announced: list[RecordingSegment],
    *,
    probe: Callable[[Path], DiskSpace] = lambda _p: ROOMY,
    opener: Callable[[Path], BinaryIO] = open_file,
    **cfg: object,
) -> CameraRecorder:
    settings = RecordingConfig.model_validate({"segment_s": 2.0, **cfg})
    return CameraRecorder(
        CameraFolder(tmp_path, "uav1", "rgb"),
        settings,
        announce=announced.append,
        url_for=lambda rel: f"http://ingest:8889/recordings/{rel}",
        probe=probe,
        opener=opener,
    )


def klv_times(path: Path | bytes) -> list[int]:
    reader = TsReader(io.BytesIO(path) if isinstance(path, bytes) else path)
    klv = KlvStreamReader()
    times = [ls.precision_time_us for unit in reader.klv() for _, ls in klv.feed(unit.data)]
    reader.close()
    return [t for t in times if t is not None]


def test_segments_are_cut_at_keyframes_keep_their_klv_and_are_announced(tmp_path: Path) -> None:
    announced: list[RecordingSegment] = []
    rec = recorder(tmp_path, announced)
    rec.start()
    feed(rec, stream(7.0))
    rec.stop()
    closed = [m for m in announced if m.change is SegmentChange.CLOSED]
    assert len(closed) == 4  # 2 s segments at the 1 s keyframes of 7 s: 0-2, 2-4, 4-6, 6-7
    assert [round((m.start - T0).total_seconds(), 1) for m in closed] == [0.0, 2.0, 4.0, 6.0]
    assert round((closed[-1].end - T0).total_seconds(), 1) == 7.0
    assert all(a.end == b.start for a, b in itertools.pairwise(closed))  # contiguous
    assert sum(m.frames for m in closed) == 70
    for message in closed:
        path = resolve(tmp_path, message.path)
        assert path is not None and message.url == f"http://ingest:8889/recordings/{message.path}"
        times = klv_times(path)
        assert times and min(times) >= int((message.start - timedelta(seconds=0.2)).timestamp() * 1e6)
    assert rec.state[0] is RecordingState.PAUSED
    assert resolve(tmp_path, "../etc/passwd") is None


def test_a_restart_removes_a_part_and_announces_the_kept_segments_again(tmp_path: Path) -> None:
    announced: list[RecordingSegment] = []
    rec = recorder(tmp_path, announced)
    rec.start()
    feed(rec, stream(3.0))
    rec.stop()
    first = {m.id for m in announced}
    part = tmp_path / "uav1" / "rgb" / T0.strftime("%Y%m%d") / f"{T0.strftime('%Y%m%dT%H%M%S')}999Z.part"
    part.write_bytes(b"cut short")
    again: list[RecordingSegment] = []
    rec = recorder(tmp_path, again)
    rec.start()
    assert wait_for(lambda: len(again) == len(first))
    rec.stop()
    assert {m.id for m in again} == first and not part.exists()


def _segment(tmp: Path, start_s: float, size: int = 100) -> SegmentFile:
    start = T0 + timedelta(seconds=start_s)
    return SegmentFile(tmp / f"{start_s}.ts", f"uav1/rgb/{start_s}", start, start + timedelta(seconds=10), size)


def test_retention_by_age_keeps_held_segments_longer_and_the_budget_takes_unheld_first(tmp_path: Path) -> None:
    day = 86_400.0
    segments = [_segment(tmp_path, s) for s in (0, 10, 5 * day, 9 * day)]
    holds = EventHolds(tmp_path, margin_s=5)
    holds.hold(T0 + timedelta(seconds=17), T0 + timedelta(seconds=18))  # holds the second segment only
    now = T0 + timedelta(days=9, seconds=20)
    rule = RetentionRule(keep_days=7, event_keep_days=30, budget_bytes=10_000)
    gone = to_remove(segments, rule, now, holds.held)
    assert [s.relative for s in gone] == ["uav1/rgb/0"]  # 9 days old, not held; the held one stays
    tight = RetentionRule(keep_days=7, event_keep_days=30, budget_bytes=200)
    gone = to_remove(segments, tight, now, holds.held)
    assert [s.relative for s in gone] == ["uav1/rgb/0", f"uav1/rgb/{5 * day}"]
    tighter = RetentionRule(keep_days=7, event_keep_days=30, budget_bytes=50)
    assert len(to_remove(segments, tighter, now, holds.held)) == 4  # the budget is hard: held ones go last
    holds.save()
    loaded = EventHolds(tmp_path, margin_s=5)
    loaded.load()
    assert loaded.ranges() == holds.ranges()


def test_the_recorder_removes_over_budget_segments_and_announces_the_removal(tmp_path: Path) -> None:
    announced: list[RecordingSegment] = []
    small = DiskSpace(total=2_000_000, free=1_500_000)
    rec = recorder(tmp_path, announced, probe=lambda _p: small, disk_share=0.1)  # 200 kB for this camera
    rec.start()
    feed(rec, stream(9.0))
    rec.stop()
    removed = [m for m in announced if m.change is SegmentChange.REMOVED]
    assert removed and all(resolve(tmp_path, m.path) is None for m in removed)
    assert sum(s.bytes for s in rec.segments) <= 200_000


def test_a_disk_below_its_floor_stops_recording_and_offers_never_block(tmp_path: Path) -> None:
    announced: list[RecordingSegment] = []
    low = DiskSpace(total=100 * 2**30, free=2**30)  # 1 % free, floor 5 %
    rec = recorder(tmp_path, announced, probe=lambda _p: low)
    rec.start()
    started = time.perf_counter()
    feed(rec, stream(3.0))
    assert wait_for(lambda: rec.state[0] is RecordingState.DISK_LOW)
    detail = rec.state[1] or ""
    rec.stop()
    assert "1.0% of the disk free, below the floor of 5.0%" in detail
    assert not [m for m in announced if m.change is SegmentChange.CLOSED]
    assert time.perf_counter() - started < 10


class FullDisk:
    """Files that take ``room`` bytes in all, then fail as a full disk does."""

    def __init__(self, room: int) -> None:
        self.room = room

    def __call__(self, path: Path) -> BinaryIO:
        disk = self

        class Limited(io.FileIO):
            def write(self, data: object) -> int:
                view = memoryview(data)  # type: ignore[arg-type]
                if disk.room < view.nbytes:
                    raise OSError(errno.ENOSPC, "No space left on device")
                disk.room -= view.nbytes
                return super().write(view)

        path.parent.mkdir(parents=True, exist_ok=True)
        return Limited(path, "wb")  # type: ignore[return-value]


def test_a_full_disk_stops_recording_with_disk_low_and_keeps_what_was_whole(tmp_path: Path) -> None:
    announced: list[RecordingSegment] = []
    changes: list[RecordingState] = []
    rec = recorder(tmp_path, announced, opener=FullDisk(room=150_000))
    rec._on_change = lambda: changes.append(rec.state[0])
    rec.start()
    feed(rec, stream(8.0))
    assert wait_for(lambda: RecordingState.DISK_LOW in changes)
    state, detail = rec.state
    rec.stop()
    assert state is RecordingState.DISK_LOW and "full" in (detail or "")
    assert not list((tmp_path / "uav1" / "rgb").glob("*/*.part"))
    for message in announced:
        assert resolve(tmp_path, message.path) is not None


def test_a_slow_disk_drops_units_pauses_and_never_stalls_the_capture_thread(tmp_path: Path) -> None:
    gate = threading.Event()

    def slow(path: Path) -> BinaryIO:
        gate.wait(5.0)  # the disk does not answer for a while
        return open_file(path)

    announced: list[RecordingSegment] = []
    rec = recorder(tmp_path, announced, opener=slow, queue_units=20)
    seen: list[tuple[RecordingState, str | None]] = []
    rec._on_change = lambda: seen.append(rec.state)
    rec.start()
    started = time.perf_counter()
    feed(rec, stream(4.0))
    offered_s = time.perf_counter() - started
    gate.set()
    assert rec.dropped > 0
    assert wait_for(lambda: any(s is RecordingState.PAUSED and "too slow" in (d or "") for s, d in seen))
    rec.stop()
    assert offered_s < 4.0
    assert any(m.change is SegmentChange.CLOSED for m in announced)  # it records again after the gap


def test_a_clip_is_cut_from_segments_with_its_klv_and_as_mp4(tmp_path: Path) -> None:
    announced: list[RecordingSegment] = []
    rec = recorder(tmp_path, announced)
    rec.start()
    feed(rec, stream(6.0))
    rec.stop()
    segments = [
        ClipSegment(m.start, path)
        for m in announced
        if m.change is SegmentChange.CLOSED and (path := resolve(tmp_path, m.path)) is not None
    ]
    start, end = T0 + timedelta(seconds=2.5), T0 + timedelta(seconds=4.5)
    out = io.BytesIO()
    clip = write_clip(segments, start, end, out, "ts")
    assert clip.start == T0 + timedelta(seconds=2)  # the keyframe before the asked start
    assert clip.frames == 25 and clip.klv_units >= 24
    times = klv_times(out.getvalue())
    assert min(times) >= int((T0 + timedelta(seconds=2)).timestamp() * 1e6)
    assert max(times) < int(end.timestamp() * 1e6)
    mp4 = io.BytesIO()
    assert write_clip(segments, start, end, mp4, "mp4").frames == 25
    mp4.seek(0)
    with av.open(mp4) as container:
        assert sum(1 for _ in container.decode(video=0)) == 25
    with pytest.raises(ValueError):
        write_clip(segments, end, start, io.BytesIO())
