"""Operator commands for the cameras ingest owns: zoom (digital or MAVLink optical) and point (MAVLink gimbal).

Commands for cameras this instance does not own (the simulator's, another instance's) are left alone: their
owner answers them. Every command handled is answered on the camera's ack topic: DONE when carried out here
(digital zoom), ACCEPTED when sent on to the autopilot (its own acknowledgement is not awaited), REJECTED
with the reason when it cannot be carried out, FAILED when sending it failed. Each is logged with the issuer
it names, to be checked against the back end's audit trail (a command the back end did not send is not in it).
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import AssetConfig, CameraConfig
from services.ingest.mavlink_out import AutopilotLink
from services.ingest.pipeline import CameraPipeline
from services.ingest.pointing import Aim, PointingError, aim_at, aim_through_pixel
from shared.bus import Delivery
from shared.contracts.base import utc_now
from shared.contracts.commands import AckStatus, CommandAck, PointCommand, ZoomCommand
from shared.contracts.frames import PoseQuality

logger = logging.getLogger(__name__)

PublishAck = Callable[[CommandAck], None]


@dataclass
class CameraTarget:
    """What a command for one camera may act on."""

    asset: AssetConfig
    camera: CameraConfig
    pipeline: CameraPipeline
    poses: PoseBuffer | None
    autopilot: AutopilotLink | None


@dataclass(frozen=True, slots=True)
class Outcome:
    """What happened to a command."""

    status: AckStatus
    reason: str | None = None


class CommandHandler:
    """Carries out zoom and point commands and acknowledges each."""

    def __init__(self, service: str, targets: dict[tuple[str, str], CameraTarget], publish_ack: PublishAck) -> None:
        self.service = service
        self.targets = targets
        self._publish_ack = publish_ack
        self.by_issuer: Counter[str] = Counter()
        """Commands carried out, per the issuer each names (logged with each and at stop)."""

    def handle(self, delivery: Delivery) -> None:
        """Bus handler for both command topics."""
        message = delivery.message
        if not isinstance(message, ZoomCommand | PointCommand):
            return
        target = self.targets.get((message.asset, message.camera))
        if target is None:
            logger.debug("command %s for %s/%s is not ours", message.id, message.asset, message.camera)
            return
        try:
            outcome = self.zoom(target, message) if isinstance(message, ZoomCommand) else self.point(target, message)
        except PointingError as exc:
            outcome = Outcome(AckStatus.REJECTED, str(exc))
        except OSError as exc:
            outcome = Outcome(AckStatus.FAILED, f"could not send to the autopilot: {exc}")
        self.by_issuer[message.issued_by] += 1
        logger.info(
            "%s/%s: %s command %s issued by %r (%d from it): %s%s",
            message.asset,
            message.camera,
            message.kind,
            message.id,
            message.issued_by,
            self.by_issuer[message.issued_by],
            outcome.status.value,
            f" ({outcome.reason})" if outcome.reason else "",
        )
        self._publish_ack(
            CommandAck.answer(
                message.id, message.kind, message.asset, message.camera, outcome.status, self.service, outcome.reason
            )
        )

    def zoom(self, target: CameraTarget, command: ZoomCommand) -> Outcome:
        """Digital zoom here, or optical zoom through MAVLink."""
        cfg = target.camera.zoom
        if command.zoom > cfg.max_zoom:
            return Outcome(AckStatus.REJECTED, f"zoom {command.zoom:g} is beyond this camera's {cfg.max_zoom:g}")
        if cfg.mode == "digital":
            target.pipeline.set_digital_zoom(command.zoom)
            return Outcome(AckStatus.DONE)
        if target.autopilot is None:
            return Outcome(AckStatus.REJECTED, "no autopilot configured for optical zoom")
        target.autopilot.zoom(command.zoom, cfg.max_zoom, cfg.target_component)
        return Outcome(AckStatus.ACCEPTED)

    def _aim(self, target: CameraTarget, command: PointCommand) -> Aim:
        poses = target.poses
        when = target.pipeline.last_capture or utc_now()
        aligned = poses.at(when) if poses is not None else None
        if aligned is None or aligned.pose is None:
            raise PointingError("no current pose of the asset (telemetry missing)")
        if aligned.quality is PoseQuality.STALE:
            raise PointingError(f"the asset's pose is stale ({aligned.age_s:.1f} s old)")
        pose = aligned.pose
        if command.location is not None:
            loc = command.location
            return aim_at(pose, target.asset.ground, loc.lat, loc.lon, loc.alt_m)
        assert command.pixel is not None
        intrinsics = target.pipeline.intrinsics()
        if intrinsics is None:
            raise PointingError("the camera has no calibration or hfov_deg to turn a pixel into a direction")
        optical = pose.camera.zoom if pose.camera is not None and pose.camera.zoom is not None else 1.0
        zoomed = intrinsics.zoomed(optical * target.pipeline.digital_zoom)
        return aim_through_pixel(pose, zoomed, command.pixel.u, command.pixel.v)

    def point(self, target: CameraTarget, command: PointCommand) -> Outcome:
        """Gimbal angles from the current pose, sent to the autopilot."""
        gimbal = target.camera.gimbal
        if gimbal is None or target.autopilot is None:
            return Outcome(AckStatus.REJECTED, f"camera {target.camera.name} has no controllable gimbal")
        aim = self._aim(target, command)
        if not gimbal.pitch_min_deg <= aim.pitch_deg <= gimbal.pitch_max_deg:
            return Outcome(
                AckStatus.REJECTED,
                f"pitch {aim.pitch_deg:.1f} deg is outside the gimbal's range "
                f"{gimbal.pitch_min_deg:g}..{gimbal.pitch_max_deg:g}",
            )
        if gimbal.mode == "roi" and command.location is not None:
            loc = command.location
            h = target.asset.ground.height_m if loc.alt_m is None else loc.alt_m
            target.autopilot.roi(loc.lat, loc.lon, h - target.asset.ground.geoid_undulation_m, gimbal.gimbal_device_id)
        else:
            target.autopilot.pitch_yaw(aim.pitch_deg, aim.yaw_deg, gimbal.gimbal_device_id)
        logger.info(
            "%s/%s: gimbal to yaw %.1f pitch %.1f", target.asset.name, target.camera.name, aim.yaw_deg, aim.pitch_deg
        )
        return Outcome(AckStatus.ACCEPTED)
