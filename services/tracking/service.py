"""Wiring of the tracking service: frames, detections and track commands in; track updates and acks out."""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable, Hashable
from datetime import datetime

import numpy as np

from services.tracking.boxes import ScoredBox
from services.tracking.config import TrackingSettings
from services.tracking.frames import Frame, FrameDecodeError
from services.tracking.mot import MultiObjectTracking
from services.tracking.single import SingleTracking, StartRefused, StopRefused, TrackUpdate
from shared.bus import Bus, Delivery
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.commands import AckStatus, CommandAck, TrackStartCommand, TrackStopCommand
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.detections import Detections
from shared.contracts.frames import FrameHeader, FrameRef
from shared.contracts.topics import CommandKind, Filters
from shared.contracts.tracks import TrackUpdate as TrackMessage
from shared.staleness import Staleness

logger = logging.getLogger(__name__)

SERVICE = "tracking"
Outbox = list[tuple[str, Message]]


class TrackingService:
    """The service's handlers; each returns the (topic, message) pairs to publish."""

    def __init__(self, settings: TrackingSettings, *, wall: Callable[[], float] = time.time) -> None:
        self.settings = settings
        self.single = SingleTracking(settings.single, settings.models)
        self.mot = MultiObjectTracking(settings.mot)
        self._refs: dict[str, dict[Hashable, FrameRef]] = {}
        self._frames: dict[str, dict[int, Frame]] = {}
        self._commands: dict[str, str] = {}
        self._latest_capture: dict[str, datetime] = {}
        self._latest_seq: dict[str, int] = {}
        self.late_detections = 0
        self.by_issuer: Counter[str] = Counter()
        """Track commands handled, per the issuer each names (logged with each and at stop)."""
        self.staleness = Staleness(settings.staleness_budget_s, wall)
        self._lock = threading.Lock()

    def handle_frame(self, header: FrameHeader, image: bytes) -> Outbox:
        """Move every track of the frame's camera onto it."""
        ref = header.frame
        if not self.settings.serves(ref.asset, ref.camera) or not self.staleness.admit(ref.capture_time):
            return []
        camera = f"{ref.asset}/{ref.camera}"
        frame = Frame(ref.seq, jpeg=image, size=(ref.width, ref.height))
        with self._lock:
            refs = self._refs.setdefault(camera, {})
            refs[ref.seq] = ref
            if len(refs) > self.settings.single.frame_buffer:
                del refs[next(iter(refs))]
            recent = self._frames.setdefault(camera, {})
            recent[ref.seq] = frame
            if len(recent) > self.settings.frame_memory:
                recent.pop(next(iter(recent))).release()
            updates = self.single.process_frame(camera, frame)
            return [self._message(u) for u in updates]

    def handle_detections(self, message: Detections) -> Outbox:
        """Give a frame's detections their multi-object track ids, and offer them to lost single tracks.

        Only detections of confirmed tracks are published (``tracked``); the others make no object.

        Detections of a frame captured no later than the last one the camera's tracks have seen (a copy sent
        again, or a frame overtaken by a later one from another detection worker) are counted and left: a
        tracker stepped back in time would move every track the wrong way. Detections older than the
        staleness budget are dropped (counted) the same way. The gap in frame numbers since the camera's last
        detected frame tells the tracker how many frames the detector skipped.
        """
        ref = message.frame
        if not self.settings.serves(ref.asset, ref.camera) or not self.staleness.admit(ref.capture_time):
            return []
        camera = f"{ref.asset}/{ref.camera}"
        found = [
            ScoredBox((d.box.x1, d.box.y1, d.box.width, d.box.height), d.label.value, d.score)
            for d in message.detections
        ]
        with self._lock:
            latest = self._latest_capture.get(camera)
            if latest is not None and ref.capture_time <= latest:
                self.late_detections += 1
                logger.debug("%s seq %d: detections of an earlier frame than the last; left", camera, ref.seq)
                return []
            self._latest_capture[camera] = ref.capture_time
            last_seq = self._latest_seq.get(camera)
            self._latest_seq[camera] = ref.seq
            gap = ref.seq - last_seq if last_seq is not None and ref.seq > last_seq else 1
            frame = self._frames.get(camera, {}).get(ref.seq)
            ids = self.mot.update(camera, found, _pixels(frame), gap)
            out = self._tracked(message, ids)
            if found:
                out += [self._message(u) for u in self.single.reacquire(camera, ref.seq, found)]
            return out

    def _tracked(self, message: Detections, ids: list[str | None]) -> Outbox:
        """The frame's confirmed detections with their track ids; none while every track is unconfirmed.

        A detection whose track is not confirmed yet (younger than ``mot.confirm_hits`` frames) is left
        out: it has no stable id, so downstream it would become an object of one frame.
        """
        detections = [
            d.model_copy(update={"track_id": track})
            for d, track in zip(message.detections, ids, strict=True)
            if track is not None
        ]
        if not detections:
            return []
        tracked = message.model_copy(update={"id": f"{message.id}:mot", "detections": detections})
        return [(topics.tracked(message.frame.asset, message.frame.camera), tracked)]

    def handle_start(self, command: TrackStartCommand) -> Outbox:
        """Start a track, answering with an accepted or rejected acknowledgement."""
        if not self.settings.serves(command.asset, command.camera):
            return []
        box = command.box
        with self._lock:
            self.by_issuer[command.issued_by] += 1
            try:
                update = self.single.start(
                    camera=f"{command.asset}/{command.camera}",
                    box=(box.x1, box.y1, box.width, box.height),
                    kind=command.tracker.value,
                    label=command.label.value,
                    frame_key=command.frame_seq,
                )
            except StartRefused as exc:
                logger.info("track start %s issued by %r refused: %s", command.id, command.issued_by, exc.reason)
                return [self._ack(command, CommandKind.TRACK_START, AckStatus.REJECTED, exc.reason)]
            logger.info("track start %s issued by %r: track %s", command.id, command.issued_by, update.track_id)
            self._commands[update.track_id] = command.id
            ack = self._ack(command, CommandKind.TRACK_START, AckStatus.ACCEPTED, None, update.track_id)
            return [ack, self._message(update)]

    def handle_stop(self, command: TrackStopCommand) -> Outbox:
        """Stop a track, answering done or rejected."""
        if not self.settings.serves(command.asset, command.camera):
            return []
        with self._lock:
            self.by_issuer[command.issued_by] += 1
            try:
                update = self.single.stop(command.track_id, camera=f"{command.asset}/{command.camera}")
            except StopRefused as exc:
                logger.info("track stop %s issued by %r refused: %s", command.id, command.issued_by, exc.reason)
                return [self._ack(command, CommandKind.TRACK_STOP, AckStatus.REJECTED, exc.reason)]
            logger.info("track stop %s issued by %r: track %s", command.id, command.issued_by, command.track_id)
            message = self._message(update)
            self._commands.pop(command.track_id, None)
            return [self._ack(command, CommandKind.TRACK_STOP, AckStatus.DONE, None, command.track_id), message]

    def _message(self, update: TrackUpdate) -> tuple[str, Message]:
        ref = self._refs[update.camera][update.frame_key]
        box = update.box
        message = TrackMessage(
            track_id=update.track_id,
            frame=ref,
            tracker=update.kind,
            label=ObjectClass(update.label),
            state=update.state,
            box=None if box is None else BBox(x1=box[0], y1=box[1], x2=box[0] + box[2], y2=box[1] + box[3]),
            confidence=None if update.confidence is None else min(1.0, max(0.0, update.confidence)),
            command_id=self._commands.get(update.track_id),
        )
        return topics.tracks(ref.asset, ref.camera), message

    @staticmethod
    def _ack(
        command: TrackStartCommand | TrackStopCommand,
        kind: CommandKind,
        status: AckStatus,
        reason: str | None,
        track_id: str | None = None,
    ) -> tuple[str, Message]:
        ack = CommandAck.answer(command.id, kind, command.asset, command.camera, status, SERVICE, reason, track_id)
        return topics.command_ack(command.asset, command.camera), ack


def _pixels(frame: Frame | None) -> np.ndarray | None:
    """The frame's pixels for the camera-motion estimate; None when the frame was not seen or is corrupt."""
    if frame is None:
        return None
    try:
        return frame.image
    except FrameDecodeError:
        return None


def subscribe(service: TrackingService, bus: Bus) -> None:
    """Route the bus's deliveries to the service's handlers and publish what they return."""

    def route(handler: Callable[[Delivery], Outbox]) -> Callable[[Delivery], None]:
        def on_delivery(delivery: Delivery) -> None:
            for topic, message in handler(delivery):
                bus.publish(topic, message)

        return on_delivery

    def frame(d: Delivery) -> Outbox:
        assert isinstance(d.message, FrameHeader) and isinstance(d.data, bytes)
        return service.handle_frame(d.message, d.data)

    def detections(d: Delivery) -> Outbox:
        assert isinstance(d.message, Detections)
        return service.handle_detections(d.message)

    def start(d: Delivery) -> Outbox:
        assert isinstance(d.message, TrackStartCommand)
        return service.handle_start(d.message)

    def stop(d: Delivery) -> Outbox:
        assert isinstance(d.message, TrackStopCommand)
        return service.handle_stop(d.message)

    cameras = [tuple(c.split("/", 1)) for c in service.settings.cameras]
    if cameras:
        for asset, camera in cameras:
            bus.subscribe(Filters.camera(asset, camera, "frames"), route(frame))
            bus.subscribe(Filters.camera(asset, camera, "detections"), route(detections))
            bus.subscribe(topics.command(asset, camera, CommandKind.TRACK_START), route(start))
            bus.subscribe(topics.command(asset, camera, CommandKind.TRACK_STOP), route(stop))
    else:
        bus.subscribe(Filters.FRAMES, route(frame))
        bus.subscribe(Filters.DETECTIONS, route(detections))
        bus.subscribe(Filters.commands(CommandKind.TRACK_START), route(start))
        bus.subscribe(Filters.commands(CommandKind.TRACK_STOP), route(stop))
