"""Train the platform's centre-point detector, export it to ONNX (YOLOv8 layout) and choose its threshold on val.

    .venv/bin/python -m training.detection.train --data /work/shared/datasets/hit-uav --epochs 24 \
        --out runs/thermal --export models/thermal_detector.onnx

``--data`` is either a folder laid out like HIT-UAV (``images/``, ``annotations/`` in VOC, ``train.txt``,
``val.txt``) or a YAML file naming ``format`` and ``train``/``val`` entries with ``images``, ``labels`` and an
optional ``split``. Seeded; a checkpoint is written after every epoch and ``--resume`` continues from it.
"""

from __future__ import annotations

import argparse
import copy
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import yaml
from torch.nn import functional

from evaluation.detection.datasets import FORMATS, Sample, load_dataset, names_from_yaml
from training.detection.data import CropSampler, Targets
from training.detection.model import MAX_STRIDE, CentreNet

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Split:
    """Where one split of a data set lies."""

    fmt: str
    images: Path
    labels: Path
    split: Path | None
    names: list[str] | None


def resolve_data(data: Path) -> tuple[list[Split], list[Split]]:
    """(train, val) splits of ``--data``: a HIT-UAV-like folder, or a YAML file naming ``format`` and, for
    ``train`` and ``val``, one entry or a list of entries with ``images``, ``labels`` and an optional ``split``
    (paths relative to the YAML file)."""
    if data.is_dir():
        return (
            [Split("voc", data / "images", data / "annotations", data / "train.txt", None)],
            [Split("voc", data / "images", data / "annotations", data / "val.txt", None)],
        )
    spec = yaml.safe_load(data.read_text())
    fmt = spec["format"]
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r} is not one of {FORMATS}")
    names = names_from_yaml(data) if "names" in spec else None
    base = data.parent

    def entries(part: str) -> list[Split]:
        listed = spec[part] if isinstance(spec[part], list) else [spec[part]]
        return [
            Split(fmt, base / e["images"], base / e["labels"], base / e["split"] if e.get("split") else None, names)
            for e in listed
        ]

    return entries("train"), entries("val")


def load(splits: list[Split]) -> list[Sample]:
    """Samples of one or more splits, in order."""
    return [
        sample
        for split in splits
        for sample in load_dataset(split.images, split.labels, split.fmt, split=split.split, names=split.names)  # type: ignore[arg-type]
    ]


def focal_loss(logits: torch.Tensor, heat: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """Penalty-reduced focal loss on the class heat maps, per positive."""
    positive = heat.eq(1.0).float()
    p = torch.sigmoid(logits)
    pos = -functional.logsigmoid(logits) * (1 - p) ** 2 * positive
    neg = -functional.logsigmoid(-logits) * p**2 * (1 - heat) ** 4 * (1 - positive) * weight
    return (pos.sum() + neg.sum()) / positive.sum().clamp(min=1.0)


def regression_loss(reg: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """L1 loss of (dx, dy, log w, log h) at object centres, per centre."""
    return ((reg - target).abs() * mask).sum() / mask.sum().clamp(min=1.0)


def batch_tensors(crops: list[np.ndarray], targets: list[Targets]) -> tuple[torch.Tensor, ...]:
    """Stack crops (scaled to [0, 1], NCHW) and targets."""
    images = torch.from_numpy(np.stack(crops)).permute(0, 3, 1, 2).float() / 255.0
    heat = torch.from_numpy(np.stack([t.heat for t in targets]))
    weight = torch.from_numpy(np.stack([t.weight for t in targets]))[:, None]
    reg = torch.from_numpy(np.stack([t.reg for t in targets]))
    mask = torch.from_numpy(np.stack([t.reg_mask for t in targets]))[:, None]
    return images, heat, weight, reg, mask


def letterbox_scale(image: np.ndarray, height: int, width: int) -> float:
    """The scale letterboxing applies to ``image`` for an input of ``height`` x ``width``."""
    return min(width / image.shape[1], height / image.shape[0])


def train(args: argparse.Namespace) -> CentreNet:
    """Run (or resume) training; returns the EMA model."""
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    train_split, _ = resolve_data(args.data)
    sampler = CropSampler(load(train_split), channels=args.channels)
    height, width = args.imgsz
    model = CentreNet(num_classes=len(sampler.classes), in_channels=args.channels, width=tuple(args.width))
    ema = copy.deepcopy(model).eval()
    steps_per_epoch = len(sampler) // args.batch
    total = steps_per_epoch * args.epochs
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    warmup = min(300, total // 10)

    def lr_factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        return 0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * (step - warmup) / max(total - warmup, 1)))

    scheduler = torch.optim.lr_scheduler.LambdaLR(optimiser, lr_factor)
    start_epoch, step = 0, 0
    checkpoint = out / "checkpoint.pt"
    if args.resume and checkpoint.is_file():
        state = torch.load(checkpoint, weights_only=False)
        model.load_state_dict(state["model"])
        ema.load_state_dict(state["ema"])
        optimiser.load_state_dict(state["optimiser"])
        scheduler.load_state_dict(state["scheduler"])
        start_epoch, step = state["epoch"] + 1, state["step"]
        torch.set_rng_state(state["torch_rng"])
        logger.info("resumed from %s at epoch %d", checkpoint, start_epoch)
    scales = [letterbox_scale(image, height, width) for image in sampler.images]
    for epoch in range(start_epoch, args.epochs):
        rng = np.random.default_rng([args.seed, epoch])
        order = rng.permutation(len(sampler))
        model.train()
        started, running = time.monotonic(), np.zeros(3)
        for b in range(steps_per_epoch):
            crops, targets = [], []
            for index in order[b * args.batch : (b + 1) * args.batch]:
                crop, target = sampler.crop(int(index), rng, args.crop, scales[index], args.scale_jitter)
                crops.append(crop)
                targets.append(target)
            images, heat, weight, reg_t, mask = batch_tensors(crops, targets)
            raw = model(images)
            c = model.num_classes
            l_heat = focal_loss(raw[:, :c], heat, weight)
            l_off = regression_loss(raw[:, c : c + 2], reg_t[:, :2], mask)
            l_size = regression_loss(raw[:, c + 2 :], reg_t[:, 2:], mask)
            loss = l_heat + l_off + l_size
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            optimiser.step()
            scheduler.step()
            step += 1
            decay = 0.999 * (1 - math.exp(-step / 300))
            with torch.no_grad():
                for e, m in zip(ema.state_dict().values(), model.state_dict().values(), strict=True):
                    if e.dtype.is_floating_point:
                        e.mul_(decay).add_(m.detach(), alpha=1 - decay)
                    else:
                        e.copy_(m)
            running += (l_heat.item(), l_off.item(), l_size.item())
        running /= max(steps_per_epoch, 1)
        logger.info(
            "epoch %d/%d  heat %.4f  offset %.4f  size %.4f  lr %.2e  %.0f s",
            epoch + 1,
            args.epochs,
            *running,
            scheduler.get_last_lr()[0],
            time.monotonic() - started,
        )
        torch.save(
            {
                "model": model.state_dict(),
                "ema": ema.state_dict(),
                "optimiser": optimiser.state_dict(),
                "scheduler": scheduler.state_dict(),
                "epoch": epoch,
                "step": step,
                "torch_rng": torch.get_rng_state(),
                "args": {k: str(v) for k, v in vars(args).items()},
            },
            checkpoint,
        )
        with (out / "log.jsonl").open("a") as log:
            log.write(
                json.dumps({"epoch": epoch + 1, "heat": running[0], "offset": running[1], "size": running[2]}) + "\n"
            )
    return ema


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, required=True, help="HIT-UAV-like folder or data-set YAML")
    parser.add_argument("--epochs", type=int, default=24)
    parser.add_argument("--out", type=Path, required=True, help="run folder (checkpoint, log, metrics)")
    parser.add_argument("--export", type=Path, help="where to write the ONNX model (default OUT/model.onnx)")
    parser.add_argument("--imgsz", type=int, nargs=2, default=(320, 384), metavar=("H", "W"))
    parser.add_argument("--channels", type=int, choices=(1, 3), default=1, help="1 thermal/grey, 3 colour")
    parser.add_argument(
        "--width", type=int, nargs=5, default=(16, 32, 64, 96, 128), help="backbone channels at strides 2 to 32"
    )
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--crop", type=int, default=256, help="square training crop, multiple of 32")
    parser.add_argument("--scale-jitter", type=float, default=1.25)
    parser.add_argument("--lr", type=float, default=2e-3)
    parser.add_argument("--weight-decay", type=float, default=5e-4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--name", default="INUS centre-point detector", help="model description in metadata")
    args = parser.parse_args(argv)
    if args.crop % MAX_STRIDE or args.imgsz[0] % MAX_STRIDE or args.imgsz[1] % MAX_STRIDE:
        parser.error(f"--crop and --imgsz must be multiples of {MAX_STRIDE}")
    return args


def main(argv: list[str] | None = None) -> None:
    """Train, export, choose the threshold on val, write metrics."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    args = parse_args(argv)
    ema = train(args)
    from training.detection.export import export_and_calibrate

    export_and_calibrate(ema, args)


if __name__ == "__main__":
    main()
