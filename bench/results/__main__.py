"""``python -m bench.results``: run the benches, compare with the baseline, refresh the baseline, write the doc.

run [NAME ...] [--quick] [--timeout S]   every bench (or those named; a bench's name includes its variants)
                                         into latest.json, merged with what it holds; exit 1 if one failed
compare [--tolerance 0.15] [--judged-only]  latest beside baseline; exit 1 on a fall or a failed bench
baseline [NAME ...]                      latest's successful entries (or those named) into baseline.json,
                                         then the generated section of docs/benchmarks.md
doc [--check]                            write (or check) the generated section of docs/benchmarks.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bench.results import BASELINE, DOC, LATEST, compare, docgen, runner, runs, store

DEFAULT_TIMEOUT_S = 3600.0
"""Per bench: the soak and overload benches run 10 minutes after their stack is up."""


def cmd_run(args: argparse.Namespace) -> int:
    selected = runs.select(runs.all_runs(), args.names)
    failed = runner.run_all(selected, args.latest, quick=args.quick, timeout_s=args.timeout)
    print(f"{len(selected) - len(failed)} of {len(selected)} benches ran; results in {args.latest}")
    if failed:
        print(f"failed: {', '.join(failed)}")
        return 1
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    report = compare.compare(
        store.load(args.latest), store.load(args.baseline), tolerance=args.tolerance, judged_only=args.judged_only
    )
    print(compare.render(report, tolerance=args.tolerance))
    return 1 if report.flagged or report.failed else 0


def cmd_baseline(args: argparse.Namespace) -> int:
    latest = store.load(args.latest)
    names = [r.name for r in runs.select(runs.all_runs(), args.names)] if args.names else list(latest)
    ok = {n: latest[n] for n in names if n in latest and latest[n].get("status") == "ok"}
    skipped = sorted(set(names) & set(latest) - set(ok))
    store.save(args.baseline, store.merge(store.load(args.baseline), ok))
    print(f"baseline: {len(ok)} entries from {args.latest} ({', '.join(sorted(ok)) or 'none'})")
    if skipped:
        print(f"not copied (failed in latest): {', '.join(skipped)}")
    absent = sorted(set(names) - set(latest))
    if absent:
        print(f"not copied (not in latest): {', '.join(absent)}")
    docgen.write(args.doc, store.load(args.baseline))
    print(f"rewrote the generated section of {args.doc}")
    return 0


def cmd_doc(args: argparse.Namespace) -> int:
    baseline = store.load(args.baseline)
    if args.check:
        if docgen.current(args.doc) != docgen.render(baseline):
            print(f"{args.doc}: the generated section differs from {args.baseline}; run make bench-doc")
            return 1
        return 0
    docgen.write(args.doc, baseline)
    print(f"rewrote the generated section of {args.doc}")
    return 0


def parser() -> argparse.ArgumentParser:
    """The command line."""
    top = argparse.ArgumentParser(prog="python -m bench.results", description=__doc__.split("\n\n")[0])
    top.add_argument("--latest", type=Path, default=LATEST, help="latest results (default bench/results/latest.json)")
    top.add_argument("--baseline", type=Path, default=BASELINE, help="the committed baseline")
    top.add_argument("--doc", type=Path, default=DOC, help="the page with the generated section")
    sub = top.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run benches into latest.json")
    run.add_argument("names", nargs="*", help="benches or variants (default: all)")
    run.add_argument("--quick", action="store_true", help="each bench's quick mode (seconds; not its figures)")
    run.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="per bench, seconds")
    run.set_defaults(func=cmd_run)
    cmp = sub.add_parser("compare", help="latest beside baseline")
    cmp.add_argument("--tolerance", type=float, default=compare.TOLERANCE, help="fall flagged beyond (0.15)")
    cmp.add_argument("--judged-only", action="store_true", help="flag only the judged figures (same-run ratios)")
    cmp.set_defaults(func=cmd_compare)
    base = sub.add_parser("baseline", help="copy latest's successful entries into baseline.json, rewrite the doc")
    base.add_argument("names", nargs="*", help="benches or variants (default: every entry of latest)")
    base.set_defaults(func=cmd_baseline)
    doc = sub.add_parser("doc", help="write the generated section of docs/benchmarks.md")
    doc.add_argument("--check", action="store_true", help="exit 1 when the section differs, write nothing")
    doc.set_defaults(func=cmd_doc)
    return top


def main(argv: list[str] | None = None) -> int:
    """Run the command; its exit status."""
    args = parser().parse_args(argv)
    try:
        status: int = args.func(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return status


if __name__ == "__main__":
    sys.exit(main())
