"""A simulated camera end to end: rig, renderer, telemetry stream; frames and samples by world time."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from services.sim.world.presets import SimCamera, build_rig
from services.sim.world.render import Renderer, RenderOptions, RenderResult
from services.sim.world.rig import CameraView
from services.sim.world.scene import World
from services.sim.world.telemetry import TelemetryNoise, TelemetryStream
from shared.geometry.ground import pixels_to_ground
from shared.geometry.projection import world_to_pixel

logger = logging.getLogger(__name__)


@dataclass
class Frame:
    """One rendered frame with the true view it was rendered from."""

    seq: int
    t: float
    view: CameraView
    result: RenderResult


class SimulatedCamera:
    """Renders frames and telemetry of one preset camera in a world."""

    def __init__(
        self, world: World, cam: SimCamera, seed: int, options: RenderOptions, noise: TelemetryNoise | None = None
    ) -> None:
        self.world = world
        self.cam = cam
        self.seed = seed
        self.options = options
        salt = sum(cam.key.encode())
        self.rig = build_rig(world, cam, seed + salt)
        self.renderer = Renderer(world, cam.spec, seed=seed + salt)
        self.telemetry = TelemetryStream(self.rig, noise or TelemetryNoise(), seed + salt)

    def frame(self, seq: int, t: float) -> Frame:
        """Render frame ``seq`` at world time ``t`` (deterministic for a given seed, time and rig state)."""
        view = self.rig.view_at(t)
        blur = self.image_motion(view) if self.options.motion_blur else (0.0, 0.0)
        frame_seed = int(np.random.default_rng([self.seed, seq, int(self.options.night)]).integers(2**31))
        result = self.renderer.render(view, self.world.state_at(t), self.options, frame_seed, blur)
        return Frame(seq, t, view, result)

    def image_motion(self, view: CameraView) -> tuple[float, float]:
        """Pixel displacement of the image-centre ground point during the exposure."""
        k = view.intrinsics
        centre = np.array([[k.cx, k.cy]])
        fix = pixels_to_ground(view.pose, k, centre, self.world.ground)
        if not fix.valid[0]:
            return 0.0, 0.0
        later = self.rig.view_at(view.t + self.options.exposure_s)
        px, ok = world_to_pixel(later.pose, later.intrinsics, fix.lat, fix.lon, fix.h)
        if not ok[0]:
            return 0.0, 0.0
        return float(px[0, 0] - k.cx), float(px[0, 1] - k.cy)
