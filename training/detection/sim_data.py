"""Export the simulated world's RGB training, validation and held-out sets and the data YAML that training reads.

    .venv/bin/python -m training.detection.sim_data --out /tmp/inus_runs/rgbdata

Each set is a different world seed (different layout, paths and people), so validation (where the score
threshold is chosen) and the held-out set (where quality is measured) share nothing with training: seeds 1-5
train, seed 6 validates, seed 7 (the demo's world) is held out. Frames are spread over the flight (one every
few seconds) from both UAV presets, by day and by night. A set already exported (its ``meta.json`` exists) is
kept, so the command resumes.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path

import yaml

from services.detection.classes import PLATFORM_CLASSES
from services.sim.world.export import export_dataset

logger = logging.getLogger(__name__)

CAMERAS = ("uav1/rgb", "uav2/rgb")


@dataclass(frozen=True)
class SimSet:
    """One exported set: a world seed, frames per camera and variant, their spacing and start."""

    name: str
    seed: int
    frames: int
    interval_s: float
    start_s: float = 0.0


SETS = (
    *(SimSet(f"train_s{seed}", seed, 60, 2.5) for seed in range(1, 6)),
    SimSet("val_s6", 6, 25, 3.0, 0.7),
    SimSet("heldout_s7", 7, 50, 3.0, 1.3),
)


def export_sets(out: Path, sets: tuple[SimSet, ...] = SETS) -> None:
    """Export every set not yet under ``out``."""
    for s in sets:
        if (out / s.name / "meta.json").is_file():
            logger.info("%s already exported", s.name)
            continue
        export_dataset(
            out / s.name,
            seed=s.seed,
            n_frames=s.frames,
            cameras=CAMERAS,
            start_s=s.start_s,
            frame_interval_s=s.interval_s,
        )


def entries(out: Path, set_name: str) -> list[dict[str, str]]:
    """YOLO entries (images and labels folders, relative to ``out``) of every sequence of one set."""
    return [
        {"images": f"{set_name}/{seq.name}/images", "labels": f"{set_name}/{seq.name}/labels"}
        for seq in sorted((out / set_name).iterdir())
        if (seq / "images").is_dir()
    ]


def write_yaml(out: Path, train: list[str], val: str, name: str = "data.yaml") -> Path:
    """A training data YAML over the named sets."""
    spec = {
        "format": "yolo",
        "names": dict(enumerate(PLATFORM_CLASSES)),
        "train": [e for s in train for e in entries(out, s)],
        "val": entries(out, val),
    }
    path = out / name
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def main(argv: list[str] | None = None) -> None:
    """Export the sets and write ``OUT/data.yaml`` (train/val) and ``OUT/heldout.yaml`` (held-out as val)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="folder for the exported sets")
    args = parser.parse_args(argv)
    export_sets(args.out)
    train = [s.name for s in SETS if s.name.startswith("train")]
    print(write_yaml(args.out, train, "val_s6"))
    print(write_yaml(args.out, train, "heldout_s7", "heldout.yaml"))


if __name__ == "__main__":
    main()
