"""Benchmark results: run the benches into ``latest.json``, compare with ``baseline.json``, write the docs' table.

- ``runs``: which benches there are (every ``bench/*.py``, found on disk) and their declared variants;
- ``runner``: runs one bench in a subprocess and records its JSON with the command, times, load and commit;
- ``store``: reads, merges and writes the results files, and flattens a bench's JSON into its figures;
- ``figures``: the one table of each figure's direction (higher or lower is better), goal and meaning;
- ``compare``: latest against baseline, a fall of more than 15 % flagged;
- ``docgen``: the generated summary section of docs/benchmarks.md.

``python -m bench.results run|compare|baseline|doc`` (``make bench``, ``bench-compare``, ``bench-baseline``,
``bench-doc``).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS_DIR = Path(__file__).resolve().parent
LATEST = RESULTS_DIR / "latest.json"
BASELINE = RESULTS_DIR / "baseline.json"
DOC = ROOT / "docs" / "benchmarks.md"
