"""The results files (``latest.json``, ``baseline.json``): ``{"benches": {run name: entry}}``, and the figures
of an entry (the numbers in its bench's JSON, nested objects flattened to dotted paths)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

Entries = dict[str, dict[str, Any]]


def load(path: Path) -> Entries:
    """The entries of a results file; none when it does not exist. A malformed file raises ``ValueError``."""
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    benches = data.get("benches") if isinstance(data, dict) else None
    if not isinstance(benches, dict) or not all(isinstance(e, dict) for e in benches.values()):
        raise ValueError(f"{path}: not a results file (an object with 'benches': {{name: entry}})")
    return benches


def save(path: Path, entries: Mapping[str, dict[str, Any]]) -> None:
    """Write the entries, in name order, atomically (a crash leaves the previous file)."""
    text = json.dumps({"benches": {name: entries[name] for name in sorted(entries)}}, indent=2) + "\n"
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def merge(into: Entries, entries: Mapping[str, dict[str, Any]], names: Iterable[str] | None = None) -> Entries:
    """``into`` with ``entries`` (or only those ``names``) replacing its entries of the same name."""
    keep = set(entries) if names is None else set(names) & set(entries)
    return {**into, **{name: entries[name] for name in keep}}


def figures(result: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """Every finite number in a bench's JSON by its dotted path (booleans, strings and lists are not figures)."""
    out: dict[str, float] = {}
    for key, value in result.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(figures(value, f"{path}."))
        elif isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            out[path] = float(value)
    return out
