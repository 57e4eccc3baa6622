"""Train MGNN-DANet on simulated harbour pairs and export it to ONNX (reproducible: seeded, checkpointed, resumable).

    .venv/bin/python -m training.usv_fusion.train --virtual-nodes 2 --seeds 1000:4000 --epochs 14 \\
        --out runs/usv_fusion/k2 --export models/usv_fusion/mgnn_danet.onnx

Suspected targets are cut from seeded harbour pairs by the service's own preprocessing and clustering and
cached under ``--cache`` (see ``training.usv_fusion.data``). Seeds whose last digit is 0 are the validation
split; the evaluation's seeds (``evaluation.usv_fusion.evaluate``) lie far outside any training range. A
checkpoint is written after every epoch and ``--resume`` continues from it; the epoch with the best
validation loss is exported.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch.nn import functional

from services.sim.harbour import point_bin
from services.usv_fusion.config import PipelineConfig
from services.usv_fusion.features import CLASSES, CLUTTER, LAND, OBSTACLE, PARTNER, SCALE_M
from training.usv_fusion.data import load_targets
from training.usv_fusion.export import export_onnx
from training.usv_fusion.model import MgnnDanet

logger = logging.getLogger(__name__)

Arrays = dict[str, NDArray[np.generic]]
TEMPLATE_PLAN = (
    (PARTNER, None, 8),
    (OBSTACLE, 1, 3),
    (OBSTACLE, 2, 3),
    (OBSTACLE, 3, 2),
    (LAND, None, 2),
    (CLUTTER, None, 2),
)
"""Templates: (class, kind code or None, count). Kinds: 1 buoy, 2 small boat, 3 vessel."""
CLASS_WEIGHTS = (2.0, 1.0, 1.0, 1.0)


def seed_range(text: str) -> range:
    """``START:END`` (END excluded)."""
    start, _, end = text.partition(":")
    return range(int(start), int(end))


def pick_templates(data: Arrays) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.int64]]:
    """Template targets from the training split: for each planned class (and kind), targets spread over counts."""
    chosen: list[int] = []
    for cls, kind, count in TEMPLATE_PLAN:
        mask = (data["cls"] == cls) & (data["n"].astype(np.int64) >= 8) & (data["purity"].astype(np.float64) >= 0.95)
        if kind is not None:
            mask &= data["kind"] == kind
        idx = np.flatnonzero(mask)
        if len(idx) < count:
            raise RuntimeError(f"only {len(idx)} candidate templates of class {CLASSES[cls]} (kind {kind})")
        idx = idx[np.argsort(data["n"][idx], kind="stable")]
        chosen += [int(idx[int(q)]) for q in np.linspace(0.15, 0.95, count) * (len(idx) - 1)]
    sel = np.array(chosen)
    return (
        data["points"][sel].astype(np.float32),
        data["context"][sel].astype(np.float32),
        data["cls"][sel].astype(np.int64),
    )


def augment(points: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    """Mirror across the line of sight, small yaw about the centroid, jitter (points are in network units)."""
    b = points.shape[0]
    out = points.clone()
    flip = torch.rand(b, generator=gen) < 0.5
    out[flip, :, 1] = -out[flip, :, 1]
    angle = (torch.rand(b, generator=gen) - 0.5) * math.radians(30.0)
    c, s = torch.cos(angle).view(b, 1), torch.sin(angle).view(b, 1)
    x, y = out[..., 0].clone(), out[..., 1].clone()
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    out[..., :3] += torch.randn(out[..., :3].shape, generator=gen) * (0.02 / SCALE_M)
    return out


def evaluate(net: MgnnDanet, data: Arrays, batch: int = 512) -> dict[str, object]:
    """Validation loss, accuracy, and partner precision/recall overall and by point-count bin."""
    net.eval()
    probs = []
    with torch.no_grad():
        for k in range(0, len(data["cls"]), batch):
            logits, _ = net(
                torch.from_numpy(data["points"][k : k + batch]), torch.from_numpy(data["context"][k : k + batch])
            )
            probs.append(torch.softmax(logits, dim=-1).numpy())
    p = np.concatenate(probs)
    cls = data["cls"].astype(np.int64)
    loss = float(-np.mean(np.log(np.clip(p[np.arange(len(cls)), cls], 1e-9, 1.0))))
    pred_partner = p[:, PARTNER] >= 0.5
    is_partner = cls == PARTNER
    bins: dict[str, dict[str, float]] = {}
    names = np.array([point_bin(int(n)) for n in data["n"]])
    for name in sorted(set(names)):
        m = names == name
        tp = int((pred_partner & is_partner & m).sum())
        fp = int((pred_partner & ~is_partner & m).sum())
        fn = int((~pred_partner & is_partner & m).sum())
        bins[name] = {
            "targets": int(m.sum()),
            "partners": int((is_partner & m).sum()),
            "precision": tp / (tp + fp) if tp + fp else float("nan"),
            "recall": tp / (tp + fn) if tp + fn else float("nan"),
            "accuracy": float((pred_partner[m] == is_partner[m]).mean()),
        }
    net.train()
    return {"loss": loss, "accuracy": float((p.argmax(1) == cls).mean()), "partner_by_bin": bins}


def train(args: argparse.Namespace) -> dict[str, object]:
    """Run (or resume) one training and export the best epoch."""
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    np.random.seed(args.seed)
    data = load_targets(seed_range(args.seeds), args.cache, PipelineConfig(), progress=not args.no_progress)
    is_val = data["seed"] % 10 == 0
    train_set = {k: v[~is_val] for k, v in data.items()}
    val_set = {k: v[is_val] for k, v in data.items()}
    t_points, t_context, t_classes = pick_templates(train_set)
    net = MgnnDanet(
        args.virtual_nodes, torch.from_numpy(t_points), torch.from_numpy(t_context), torch.from_numpy(t_classes)
    )
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=1e-4)
    steps_per_epoch = math.ceil(len(train_set["cls"]) / args.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=args.epochs * steps_per_epoch)
    gen = torch.Generator().manual_seed(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    ckpt_path = args.out / "checkpoint.pt"
    history: list[dict[str, object]] = []
    best: dict[str, object] = {"loss": float("inf")}
    start_epoch = 0
    if args.resume and ckpt_path.is_file():
        ckpt = torch.load(ckpt_path, weights_only=False)
        net.load_state_dict(ckpt["model"])
        opt.load_state_dict(ckpt["opt"])
        sched.load_state_dict(ckpt["sched"])
        gen.set_state(ckpt["gen"])
        torch.set_rng_state(ckpt["torch_rng"])
        history, best, start_epoch = ckpt["history"], ckpt["best"], ckpt["epoch"] + 1
        logger.info("resumed from epoch %d", start_epoch)
    points = torch.from_numpy(train_set["points"])
    context = torch.from_numpy(train_set["context"])
    labels = torch.from_numpy(train_set["cls"].astype(np.int64))
    weights = torch.tensor(CLASS_WEIGHTS)
    began = time.monotonic()
    for epoch in range(start_epoch, args.epochs):
        net.train()
        order = torch.randperm(len(labels), generator=gen)
        total = 0.0
        for k in range(steps_per_epoch):
            idx = order[k * args.batch : (k + 1) * args.batch]
            logits, _ = net(augment(points[idx], gen), context[idx])
            loss = functional.cross_entropy(logits, labels[idx], weight=weights)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 5.0)
            opt.step()
            sched.step()
            total += loss.item() * len(idx)
        val = evaluate(net, val_set)
        record = {"epoch": epoch, "train_loss": total / len(labels), **val, "minutes": (time.monotonic() - began) / 60}
        history.append(record)
        logger.info("epoch %d train %.4f val %.4f acc %.4f", epoch, record["train_loss"], val["loss"], val["accuracy"])
        if float(val["loss"]) < float(best["loss"]):  # type: ignore[arg-type]
            best = {"loss": val["loss"], "epoch": epoch}
            torch.save(net.state_dict(), args.out / "best.pt")
        torch.save(
            {
                "model": net.state_dict(),
                "opt": opt.state_dict(),
                "sched": sched.state_dict(),
                "gen": gen.get_state(),
                "torch_rng": torch.get_rng_state(),
                "history": history,
                "best": best,
                "epoch": epoch,
            },
            ckpt_path,
        )
        if args.max_minutes and (time.monotonic() - began) / 60 > args.max_minutes:
            logger.warning("time budget of %.0f min spent after epoch %d", args.max_minutes, epoch)
            break
    net.load_state_dict(torch.load(args.out / "best.pt", weights_only=True))
    final = evaluate(net, val_set)
    summary = {
        "virtual_nodes": args.virtual_nodes,
        "seeds": args.seeds,
        "train_targets": len(labels),
        "val_targets": len(val_set["cls"]),
        "class_counts": {CLASSES[c]: int((data["cls"] == c).sum()) for c in range(len(CLASSES))},
        "best_epoch": best.get("epoch"),
        "val": final,
        "history": history,
        "command": args.command_line,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    if args.export:
        export_onnx(net, args.export, val_set, summary)
    return summary


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--virtual-nodes", type=int, default=2, help="k movable virtual nodes (0..4)")
    p.add_argument("--seeds", default="1000:4000", help="training seeds START:END (validation: seeds ending in 0)")
    p.add_argument("--cache", type=Path, default=Path("runs/usv_fusion/cache"), help="cache of simulated targets")
    p.add_argument("--epochs", type=int, default=14)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads (the machine is shared: 1)")
    p.add_argument("--max-minutes", type=float, default=30.0, help="stop after the epoch that passes this")
    p.add_argument("--out", type=Path, default=Path("runs/usv_fusion/k2"), help="checkpoints and summary")
    p.add_argument("--export", type=Path, help="write the best model here as ONNX")
    p.add_argument("--resume", action="store_true", help="continue from --out/checkpoint.pt")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    import sys

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    args = build_parser().parse_args(argv)
    args.command_line = " ".join(["python -m training.usv_fusion.train", *(argv if argv is not None else sys.argv[1:])])
    summary = train(args)
    print(json.dumps({"best_epoch": summary["best_epoch"], "val": summary["val"]}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
