"""Which bench runs there are: one per ``bench/*.py`` (found on disk, so a new bench needs no listing), plus
the variants declared here (the same bench with other arguments, recorded under their own name)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from bench.results import ROOT


@dataclass(frozen=True)
class Run:
    """One entry of the results files: ``python -m bench.<module> <args>`` recorded as ``name``."""

    name: str
    module: str
    args: tuple[str, ...] = ()

    def argv(self, python: str, *, quick: bool) -> list[str]:
        """The command line that runs it."""
        return [python, "-m", f"bench.{self.module}", *self.args, *(["--quick"] if quick else [])]


VARIANTS = (Run("detection_rgb", "detection", ("--model", "models/rgb_detector.onnx")),)
"""Runs beside each bench's own: the detection bench also runs with the shipped RGB model (its goal too)."""


def bench_modules(root: Path = ROOT) -> list[str]:
    """Every bench on disk: ``bench/*.py`` but the package's ``__init__`` (helpers live in ``bench/support/``)."""
    return sorted(p.stem for p in (root / "bench").glob("*.py") if p.stem != "__init__")


def all_runs(root: Path = ROOT) -> list[Run]:
    """Each bench's own run, then the variants of the benches that exist, in name order."""
    modules = bench_modules(root)
    runs = [Run(m, m) for m in modules] + [v for v in VARIANTS if v.module in modules]
    return sorted(runs, key=lambda r: r.name)


def select(runs: Sequence[Run], names: Iterable[str]) -> list[Run]:
    """The runs named (a bench's name selects it and its variants); all of them when none is named.

    Raises ``ValueError`` naming what matched nothing, with what there is."""
    wanted = [n for name in names for n in name.replace(",", " ").split()]
    if not wanted:
        return list(runs)
    unknown = [n for n in wanted if not any(n in (r.name, r.module) for r in runs)]
    if unknown:
        raise ValueError(f"no bench named {', '.join(unknown)}; there are: {', '.join(r.name for r in runs)}")
    return [r for r in runs if r.name in wanted or r.module in wanted]
