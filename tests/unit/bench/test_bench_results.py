"""The bench results pipeline: comparison against the baseline, the runner's record, and the generated doc.

The comparison and the runner work on small results files and tiny bench packages the tests write; the doc
test reads the committed ``bench/results/baseline.json`` and ``docs/benchmarks.md``, so the page's generated
summary cannot drift from the measurements.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from bench.results import BASELINE, DOC, compare, docgen, runner, runs, store
from bench.results.__main__ import main
from bench.results.figures import Goal


def entry(result: dict[str, Any], *, quick: bool = False) -> dict[str, Any]:
    """A successful results entry around a bench's JSON."""
    return {
        "status": "ok",
        "command": ".venv/bin/python -m bench.x",
        "quick": quick,
        "started_utc": "2026-12-20T05:00:00Z",
        "load_before": [1.0, 1.0, 1.0],
        "load_after": [1.2, 1.0, 1.0],
        "cpus": 2,
        "commit": "0123456789abcdef",
        "dirty": False,
        "result": result,
    }


def files(tmp_path: Path, latest: dict[str, Any], baseline: dict[str, Any]) -> list[str]:
    """Write both files; the command-line options that name them."""
    (tmp_path / "latest.json").write_text(json.dumps({"benches": latest}))
    (tmp_path / "baseline.json").write_text(json.dumps({"benches": baseline}))
    return ["--latest", str(tmp_path / "latest.json"), "--baseline", str(tmp_path / "baseline.json")]


def flagged(latest: dict[str, Any], baseline: dict[str, Any]) -> set[str]:
    report = compare.compare(latest, baseline)
    return {f"{name}.{row.path}" for name, row in report.flagged}


def test_a_20_percent_fall_is_flagged_and_a_10_percent_fall_is_not(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    latest = {"bus": entry({"throughput_ratio": 0.72, "cpu_ratio": 0.9})}
    baseline = {"bus": entry({"throughput_ratio": 0.90, "cpu_ratio": 1.0})}
    assert flagged(latest, baseline) == {"bus.throughput_ratio"}
    assert main([*files(tmp_path, latest, baseline), "compare"]) == 1
    out = capsys.readouterr().out
    assert "FELL 20%" in out and "bus.throughput_ratio: 0.9 → 0.72" in out
    assert "ratios of two sides measured in the same run" in out


def test_nothing_fell_exits_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    latest = {"bus": entry({"throughput_ratio": 0.85, "added_p99_ms": 0.2})}
    baseline = {"bus": entry({"throughput_ratio": 0.90, "added_p99_ms": 0.3})}
    assert main([*files(tmp_path, latest, baseline), "compare"]) == 0
    assert "0 fell by more than 15%" in capsys.readouterr().out


def test_the_direction_is_respected() -> None:
    """Lower-is-better figures fall when they rise; a rise of a higher-is-better one is no fall."""
    latest = {
        "bus": entry({"added_p99_ms": 1.2, "throughput_ratio": 1.5}),
        "backend": entry({"rest_p95_ms": 20.0, "ingest_ratio": 0.5}),
    }
    baseline = {
        "bus": entry({"added_p99_ms": 1.0, "throughput_ratio": 0.9}),
        "backend": entry({"rest_p95_ms": 40.0, "ingest_ratio": 0.8}),
    }
    assert flagged(latest, baseline) == {"bus.added_p99_ms", "backend.ingest_ratio"}


def test_wildcard_figures_nested_paths_and_a_zero_baseline() -> None:
    latest = {
        "tracking": entry({"trackers": {"CSRT": {"ratio": 0.7}, "KCF": {"ratio": 0.95}}}),
        "overload": entry({"lost_accepted": 3}),
    }
    baseline = {
        "tracking": entry({"trackers": {"CSRT": {"ratio": 1.0}, "KCF": {"ratio": 1.0}}}),
        "overload": entry({"lost_accepted": 0}),
    }
    assert flagged(latest, baseline) == {"tracking.trackers.CSRT.ratio", "overload.lost_accepted"}


def test_undirected_figures_and_unknown_benches_are_shown_not_flagged() -> None:
    latest = {"bus": entry({"messages": 100, "paho_msgs_per_s": 1.0}), "newbench": entry({"rate": 1.0})}
    baseline = {"bus": entry({"messages": 2000, "paho_msgs_per_s": 9.0}), "newbench": entry({"rate": 10.0})}
    report = compare.compare(latest, baseline)
    assert not report.flagged
    text = compare.render(report)
    assert "newbench — not in bench/results/figures.py" in text
    rate = next(row for r in report.runs if r.name == "newbench" for row in r.rows)
    assert (rate.path, rate.baseline, rate.latest, rate.ratio) == ("rate", 10.0, 1.0, 0.1)


def test_judged_only_flags_only_same_run_ratios() -> None:
    latest = {"bus": entry({"throughput_ratio": 0.5, "bus_msgs_per_s": 100.0})}
    baseline = {"bus": entry({"throughput_ratio": 0.9, "bus_msgs_per_s": 1000.0})}
    report = compare.compare(latest, baseline, judged_only=True)
    assert [row.path for _, row in report.flagged] == ["throughput_ratio"]


def test_a_failed_bench_is_reported_and_fails_the_comparison(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    failed = {**entry({}), "status": "failed", "error": "exited 1\nTraceback\nImportError: no module bench.x"}
    del failed["result"]
    latest = {"e2e": failed, "bus": entry({"throughput_ratio": 0.9})}
    baseline = {"e2e": entry({"video_first_frame_ms": 1000}), "bus": entry({"throughput_ratio": 0.9})}
    assert compare.compare(latest, baseline).failed == ["e2e"]
    assert main([*files(tmp_path, latest, baseline), "compare"]) == 1
    out = capsys.readouterr().out
    assert "FAILED in latest" in out and "ImportError: no module bench.x" in out and "Failed in latest: e2e." in out


def test_baseline_copies_only_successful_entries_and_rewrites_the_doc(tmp_path: Path) -> None:
    failed = {**entry({}), "status": "failed", "error": "exited 1"}
    latest = {"bus": entry({"throughput_ratio": 0.95}, quick=True), "e2e": failed}
    options = files(tmp_path, latest, {"events": entry({"detections_per_s": 2500.0})})
    doc = tmp_path / "benchmarks.md"
    doc.write_text(f"# Benchmarks\n\n{docgen.BEGIN}\nold\n{docgen.END}\n\nanalysis stays\n")
    assert main([*options, "--doc", str(doc), "baseline"]) == 0
    baseline = store.load(tmp_path / "baseline.json")
    assert sorted(baseline) == ["bus", "events"]
    text = doc.read_text()
    assert "old" not in text and text.endswith(f"{docgen.END}\n\nanalysis stays\n")
    assert (
        "| bus | `throughput_ratio` \\*: bus msg/s over raw paho's (median of rounds) | 0.95 (quick) | ≥ 0.9 | met |"
        in text
    )
    assert (
        "| events | `detections_per_s`: fixes stored and absorbed by the lifecycle per second | 2500 | ≥ 2000 | met |"
        in text
    )
    assert "| e2e | `video_first_frame_ms`: login → first video frame | — | < 2000 | not measured |" in text
    assert main([*options, "--doc", str(doc), "doc", "--check"]) == 0
    doc.write_text(text.replace("| met |", "| not met |", 1))
    assert main([*options, "--doc", str(doc), "doc", "--check"]) == 1


def test_the_docs_summary_is_what_the_baseline_gives() -> None:
    """docs/benchmarks.md's generated section matches baseline.json and figures.py (run make bench-doc)."""
    assert docgen.current(DOC) == docgen.render(store.load(BASELINE)), "docs/benchmarks.md is stale: make bench-doc"


def test_a_bench_name_selects_its_variants() -> None:
    every = runs.all_runs()
    assert [r.name for r in runs.select(every, ["detection"])] == ["detection", "detection_rgb"]
    assert [r.name for r in runs.select(every, ["bus e2e"])] == ["bus", "e2e"]
    with pytest.raises(ValueError, match="no bench named nosuch"):
        runs.select(every, ["nosuch"])


BENCHES = {
    "good": 'import json, sys\nprint("warming up")\nprint(json.dumps({"rate": 5, "quick": "--quick" in sys.argv}))\n',
    "boom": 'import sys\nprint("step 1 done", file=sys.stderr)\nraise SystemExit("kaput: no broker")\n',
    "chatty": 'print("a figure, but no JSON")\n',
    "slow": "import time\ntime.sleep(60)\n",
}


def test_the_runner_records_each_bench_and_failures_do_not_stop_the_others(tmp_path: Path) -> None:
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "__init__.py").write_text("")
    for name, source in BENCHES.items():
        (tmp_path / "bench" / f"{name}.py").write_text(source)
    latest = tmp_path / "latest.json"
    store.save(latest, {"kept": entry({"rate": 1})})
    found = runs.all_runs(tmp_path)
    assert [r.name for r in found] == ["boom", "chatty", "good", "slow"]
    failed = runner.run_all(found, latest, quick=True, timeout_s=5.0, root=tmp_path, echo=None)
    assert failed == ["boom", "chatty", "slow"]
    got = store.load(latest)
    assert sorted(got) == ["boom", "chatty", "good", "kept", "slow"]
    good = got["good"]
    assert good["status"] == "ok" and good["result"] == {"rate": 5, "quick": True}
    assert good["command"] == "python -m bench.good --quick" and good["quick"] is True
    assert len(good["load_before"]) == 3 and len(good["load_after"]) == 3 and good["cpus"] >= 1
    assert good["started_utc"].endswith("Z") and good["commit"] is None
    assert got["boom"]["status"] == "failed" and got["boom"]["returncode"] == 1
    assert got["boom"]["error"].startswith("exited 1") and "kaput: no broker" in got["boom"]["error"]
    assert "step 1 done" in got["boom"]["error"]
    assert "not a JSON object" in got["chatty"]["error"] and "no JSON" in got["chatty"]["error"]
    assert got["slow"]["error"].startswith("ran past its limit of 5 s") and got["slow"]["wall_s"] < 30


def test_the_interpreter_is_shown_relative_to_the_repository(tmp_path: Path) -> None:
    python = tmp_path / ".venv" / "bin" / "python"
    shown = runner.shown_command([str(python), "-m", "bench.bus", "--quick"], tmp_path)
    assert shown == ".venv/bin/python -m bench.bus --quick"
    assert runner.shown_command([sys.executable, "-m", "bench.bus"], tmp_path / "elsewhere") == "python -m bench.bus"


def test_figures_are_the_numbers_of_the_json_by_dotted_path() -> None:
    result = {"a": 1, "b": {"c": 2.5, "d": "text", "e": [1, 2]}, "ok": True, "nan": float("nan"), "none": None}
    assert store.figures(result) == {"a": 1.0, "b.c": 2.5}


def test_goals() -> None:
    assert Goal(">=", 0.9).met(0.9) and not Goal(">=", 0.9).met(0.89)
    assert Goal("<", 1).met(0.99) and not Goal("<", 1).met(1.0)
    assert Goal("within", 0.85, 0.95).met(0.9) and not Goal("within", 0.85, 0.95).met(0.96)
    assert (str(Goal(">=", 1_000_000)), str(Goal("<", 300)), str(Goal("within", 0.85, 0.95))) == (
        "≥ 1,000,000",
        "< 300",
        "0.85–0.95",
    )
