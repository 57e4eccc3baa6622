"""Latest results beside the baseline: each figure, its ratio, and a flag where it fell by more than 15 %.

A figure *fell* when it moved against its direction (``figures.FIGURES``): a higher-is-better figure by
``(baseline - latest) / baseline``, a lower-is-better one by ``(latest - baseline) / baseline``; from a baseline
of 0 any worsening counts as a full fall. Figures with no direction are shown, never flagged. A bench whose
latest run failed is reported with its error, and fails the comparison like a fall.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from bench.results import store
from bench.results.figures import FIGURES, Better, Figure, figure

TOLERANCE = 0.15
JUDGED_NOTE = (
    "Judged figures (marked *) are ratios of two sides measured in the same run, which the machine's load "
    "disturbs far less; absolute rates and latencies move with the load, so compare them only between runs "
    "on equally quiet machines."
)


@dataclass(frozen=True)
class Row:
    """One figure of one run."""

    path: str
    baseline: float | None
    latest: float | None
    declared: Figure | None
    fell: float | None
    flagged: bool

    @property
    def ratio(self) -> float | None:
        """latest / baseline."""
        if self.latest is None or self.baseline is None or self.baseline == 0:
            return None
        return self.latest / self.baseline

    @property
    def goal_met(self) -> bool | None:
        """Whether the latest figure meets its goal; None without a goal or a latest figure."""
        if self.declared is None or self.declared.goal is None or self.latest is None:
            return None
        return self.declared.goal.met(self.latest)


@dataclass(frozen=True)
class RunReport:
    """One run: its entries in both files and its figures."""

    name: str
    latest: Mapping[str, Any] | None
    baseline: Mapping[str, Any] | None
    rows: list[Row] = field(default_factory=list)

    @property
    def failed(self) -> bool:
        """Its latest run failed."""
        return self.latest is not None and self.latest.get("status") != "ok"


@dataclass(frozen=True)
class Report:
    """Every run of either file."""

    runs: list[RunReport]

    @property
    def flagged(self) -> list[tuple[str, Row]]:
        """(run, row) of every figure that fell beyond the tolerance."""
        return [(r.name, row) for r in self.runs for row in r.rows if row.flagged]

    @property
    def failed(self) -> list[str]:
        """The runs whose latest entry failed."""
        return [r.name for r in self.runs if r.failed]


def fall(declared: Figure | None, baseline: float, latest: float) -> float | None:
    """How far ``latest`` is worse than ``baseline`` in the figure's direction (negative: better); None without one."""
    if declared is None or declared.better is None:
        return None
    worse = baseline - latest if declared.better is Better.HIGHER else latest - baseline
    if baseline == 0:
        return math.inf if worse > 0 else 0.0
    return worse / abs(baseline)


def _figures(entry: Mapping[str, Any] | None) -> dict[str, float]:
    if entry is None or entry.get("status") != "ok" or not isinstance(entry.get("result"), Mapping):
        return {}
    return store.figures(entry["result"])


def compare_run(
    name: str,
    latest: Mapping[str, Any] | None,
    baseline: Mapping[str, Any] | None,
    *,
    tolerance: float = TOLERANCE,
    judged_only: bool = False,
) -> RunReport:
    """The rows of one run: every figure of either entry, declared figures first."""
    now, then = _figures(latest), _figures(baseline)
    rows = []
    for path in [*now, *(p for p in then if p not in now)]:
        declared = figure(name, path)
        new, old = now.get(path), then.get(path)
        fell = fall(declared, old, new) if new is not None and old is not None else None
        judged = declared is not None and declared.judged
        flagged = fell is not None and fell > tolerance and (judged or not judged_only)
        rows.append(Row(path, old, new, declared, fell, flagged))
    rows.sort(key=lambda r: r.declared is None or r.declared.better is None)
    return RunReport(name, latest, baseline, rows)


def compare(
    latest: Mapping[str, Mapping[str, Any]],
    baseline: Mapping[str, Mapping[str, Any]],
    *,
    tolerance: float = TOLERANCE,
    judged_only: bool = False,
) -> Report:
    """Every run in either file, by name."""
    names = sorted(set(latest) | set(baseline))
    return Report(
        [compare_run(n, latest.get(n), baseline.get(n), tolerance=tolerance, judged_only=judged_only) for n in names]
    )


def value(x: float | None) -> str:
    """A figure for reading: thousands separated when large, four significant digits otherwise."""
    if x is None:
        return "—"
    return f"{x:,.0f}" if abs(x) >= 10_000 else f"{x:.4g}"


def _load(entry: Mapping[str, Any], key: str) -> str:
    """The 1-minute load average of ``load_before`` or ``load_after``."""
    loads = entry.get(key)
    return value(loads[0]) if isinstance(loads, list) and loads else "?"


def provenance(entry: Mapping[str, Any]) -> str:
    """When, how and on what an entry was measured, in one line."""
    commit = (entry.get("commit") or "?")[:9] + ("+changes" if entry.get("dirty") else "")
    mode = "quick" if entry.get("quick") else "full"
    return (
        f"{entry.get('started_utc', '?')} {mode}, load {_load(entry, 'load_before')} → {_load(entry, 'load_after')}, "
        f"{entry.get('cpus', '?')} CPUs, {commit}: {entry.get('command', '?')}"
    )


def _row_text(row: Row) -> list[str]:
    declared = row.declared
    name = row.path + (" *" if declared is not None and declared.judged else "")
    better = declared.better.value if declared is not None and declared.better is not None else ""
    goal = ""
    if declared is not None and declared.goal is not None:
        met = row.goal_met
        goal = f"{declared.goal}" + ("" if met is None else (" met" if met else " not met"))
    verdict = ""
    if row.flagged and row.fell is not None:
        verdict = "FELL " + ("from 0" if math.isinf(row.fell) else f"{row.fell:.0%}")
    elif row.latest is None:
        verdict = "not in latest"
    ratio = row.ratio
    return [
        name,
        value(row.baseline),
        value(row.latest),
        "—" if ratio is None else f"{ratio:.3f}",
        better,
        goal,
        verdict,
    ]


def _table(lines: list[list[str]]) -> list[str]:
    widths = [max(len(line[i]) for line in lines) for i in range(len(lines[0]))]
    right = {1, 2, 3}
    out = []
    for line in lines:
        cells = [c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(line, widths, strict=True))]
        out.append("  " + "  ".join(cells).rstrip())
    return out


def render(report: Report, *, tolerance: float = TOLERANCE) -> str:
    """The comparison as text: per run its provenance and figures, then what fell and what failed."""
    out = [
        f"Latest beside baseline; a figure that fell by more than {tolerance:.0%} against its direction is flagged.",
        JUDGED_NOTE,
    ]
    for run in report.runs:
        title = FIGURES[run.name].title if run.name in FIGURES else "not in bench/results/figures.py: shown only"
        out += ["", f"{run.name} — {title}"]
        for label, entry in (("latest  ", run.latest), ("baseline", run.baseline)):
            out.append(f"  {label} " + (provenance(entry) if entry is not None else "none"))
        if run.latest is not None and run.baseline is not None and run.latest.get("quick") != run.baseline.get("quick"):
            out.append("  (one is a quick run, the other full: not like for like)")
        if run.failed:
            assert run.latest is not None
            tail = str(run.latest.get("error", "")).strip().splitlines()[-12:]
            out += ["  FAILED in latest:", *(f"    {line}" for line in tail)]
        if run.rows:
            header = ["figure", "baseline", "latest", "latest/baseline", "better", "goal", ""]
            out += _table([header, *(_row_text(r) for r in run.rows)])
    flagged, failed = report.flagged, report.failed
    compared = sum(1 for r in report.runs for row in r.rows if row.fell is not None)
    out += ["", f"{compared} figures with a direction compared; {len(flagged)} fell by more than {tolerance:.0%}."]
    out += [f"  {name}.{row.path}: {value(row.baseline)} → {value(row.latest)}" for name, row in flagged]
    if failed:
        out.append(f"Failed in latest: {', '.join(failed)}.")
    return "\n".join(out)
