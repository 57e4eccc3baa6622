"""Video sources on real files, and the camera worker's states: retry, recover, stall, fail."""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.ingest.assets import FileSource, ImagesSource
from services.ingest.camera import CameraWorker, RetryPolicy
from services.ingest.sources import DecodeError, FileVideo, Grab, ImageFolder, PushedFrames, SourceEnded, SourceError
from shared.contracts.assets import StreamState
from tests.unit.ingest.ingest_media import T0, write_images, write_video


def bar_index(image: np.ndarray) -> int:
    """Which frame of ``frame_image`` this is (the bright bar's column / 10)."""
    column = image[5:15].mean(axis=(0, 2)) if image.ndim == 3 else image[5:15].mean(axis=0)
    return int(np.argmax(column > 200)) // 10


def wait_for(predicate: Callable[[], bool], timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def test_file_frames_carry_start_time_plus_file_time(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.mp4", 12, fps=10.0)
    source = FileVideo(FileSource(kind="file", path=path, realtime=False, start_time=T0), path)
    source.open()
    grabs = [source.read() for _ in range(12)]
    assert [bar_index(g.image) for g in grabs] == list(range(12))
    assert [round((g.capture_time - T0).total_seconds(), 3) for g in grabs] == [i / 10 for i in range(12)]
    with pytest.raises(SourceEnded, match="end of file"):
        source.read()
    source.close()


def test_looping_file_replays_its_recorded_timeline_or_goes_on(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.mp4", 5, fps=10.0)
    recorded = FileVideo(FileSource(kind="file", path=path, loop=True, realtime=False, start_time=T0), path)
    recorded.open()
    times = [(recorded.read().capture_time - T0).total_seconds() for _ in range(7)]
    assert times[5] == pytest.approx(0.0) and times[6] == pytest.approx(0.1)
    live = FileVideo(FileSource(kind="file", path=path, loop=True, realtime=False), path)
    live.open()
    stamps = [live.read().capture_time for _ in range(7)]
    assert (stamps[5] - stamps[0]).total_seconds() == pytest.approx(0.5)
    assert all(b > a for a, b in itertools.pairwise(stamps))


def test_realtime_file_is_paced(tmp_path: Path) -> None:
    path = write_video(tmp_path / "clip.mp4", 6, fps=20.0)
    source = FileVideo(FileSource(kind="file", path=path), path)
    source.open()
    start = time.monotonic()
    for _ in range(6):
        source.read()
    assert time.monotonic() - start >= 0.2


def test_missing_and_corrupt_files_are_source_errors(tmp_path: Path) -> None:
    missing = tmp_path / "none.mp4"
    with pytest.raises(SourceError, match="no such file"):
        FileVideo(FileSource(kind="file", path=missing), missing).open()
    corrupt = tmp_path / "bad.mp4"
    corrupt.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(range(256)) * 40)
    source = FileVideo(FileSource(kind="file", path=corrupt), corrupt)
    with pytest.raises(SourceError):
        source.open()
        source.read()


def test_image_folder_in_sorted_order_and_bad_image_skipped(tmp_path: Path) -> None:
    folder = write_images(tmp_path / "seq", 5)
    (folder / "frame_0002.png").write_bytes(b"not a png")
    (folder / "notes.txt").write_text("ignored")
    source = ImageFolder(ImagesSource(kind="images", folder=folder, fps=5.0, realtime=False, start_time=T0), folder)
    source.open()
    seen: list[tuple[int, float]] = []
    errors = 0
    for _ in range(5):
        try:
            grab = source.read()
        except DecodeError:
            errors += 1
            continue
        seen.append((bar_index(grab.image), (grab.capture_time - T0).total_seconds()))
    assert seen == [(0, 0.0), (1, 0.2), (3, 0.6), (4, 0.8)] and errors == 1
    with pytest.raises(SourceEnded):
        source.read()
    with pytest.raises(SourceError, match="no images"):
        ImageFolder(ImagesSource(kind="images", folder=tmp_path, pattern="*.jpg"), tmp_path).open()


def test_worker_retries_a_missing_file_with_backoff_then_recovers(tmp_path: Path) -> None:
    path = tmp_path / "late.mp4"
    grabs: list[Grab] = []
    changes = threading.Event()
    source = FileVideo(FileSource(kind="file", path=path, realtime=False, loop=True), path)
    worker = CameraWorker(
        "a/c", source, grabs.append, RetryPolicy(retry_min_s=0.05, retry_max_s=0.2), on_change=changes.set
    )
    worker.start()
    try:
        assert wait_for(lambda: worker.status().state is StreamState.RETRYING)
        status = worker.status()
        assert status.detail is not None and "no such file" in status.detail and "attempt" in status.detail
        assert changes.is_set()
        assert wait_for(lambda: worker.status().attempts >= 3)
        write_video(tmp_path / "tmp.mp4", 5).rename(path)
        assert wait_for(lambda: worker.status().state is StreamState.OK and len(grabs) > 5)
        assert worker.status().attempts == 0 and worker.status().detail is None
    finally:
        worker.stop()


def test_worker_gives_up_or_fails_at_end_without_loop(tmp_path: Path) -> None:
    missing = tmp_path / "none.mp4"
    worker = CameraWorker(
        "a/c",
        FileVideo(FileSource(kind="file", path=missing), missing),
        lambda g: None,
        RetryPolicy(retry_min_s=0.01, retry_max_s=0.01, give_up_after=3),
    )
    worker.start()
    assert wait_for(lambda: not worker.alive)
    assert worker.status().state is StreamState.FAILED and "gave up after 3" in (worker.status().detail or "")
    path = write_video(tmp_path / "once.mp4", 3)
    ended = CameraWorker(
        "a/c", FileVideo(FileSource(kind="file", path=path, realtime=False), path), lambda g: None, RetryPolicy()
    )
    ended.start()
    assert wait_for(lambda: not ended.alive)
    assert ended.status().state is StreamState.FAILED and ended.status().frames == 3


def test_stall_then_retry_and_a_handler_error_does_not_kill_the_worker() -> None:
    pushed = PushedFrames("sim a/c", timeout_s=0.6)
    calls: list[int] = []

    def handler(grab: Grab) -> None:
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("bug in a frame handler")

    worker = CameraWorker("a/c", pushed, handler, RetryPolicy(retry_min_s=0.05, stall_timeout_s=0.2))
    worker.start()
    try:
        pushed.push(b"\xff\xd8" + bytes(100), T0)  # not decodable: a decode error, skipped
        ok, good = cv2.imencode(".jpg", np.zeros((16, 16, 3), np.uint8))
        assert ok
        assert wait_for(lambda: worker.status().decode_errors == 1)
        pushed.push(good.tobytes(), T0)  # the handler raises: retried, not fatal
        assert wait_for(lambda: worker.status().state is StreamState.RETRYING)
        pushed.push(good.tobytes(), T0 + timedelta(seconds=1))
        assert wait_for(lambda: worker.status().state is StreamState.OK)
        assert wait_for(lambda: worker.status().state is StreamState.STALLED, timeout=2.0)
        assert "no frame for" in (worker.status().detail or "")
        assert wait_for(lambda: worker.status().state is StreamState.RETRYING, timeout=2.0)
        assert "no frame for 1 s" in (worker.status().detail or "")
        assert worker.alive and len(calls) == 2
    finally:
        worker.stop()
