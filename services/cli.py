"""The ``inus`` command: start any service, the local stack, and the platform's tools."""

from __future__ import annotations

import argparse
import importlib
import logging
import runpy
import sys
from collections.abc import Callable

SERVICES = ("ingest", "detection", "tracking", "localization", "usv_fusion", "backend", "sim", "stack")

Command = Callable[[argparse.Namespace], int]


def _run_service(args: argparse.Namespace) -> int:
    """Start one service as ``python -m services.<name>`` would, passing the remaining arguments."""
    module = f"services.{args.service}"
    if importlib.util.find_spec(f"{module}.__main__") is None:
        print(f"inus: service {args.service!r} has no entry point ({module}.__main__)", file=sys.stderr)
        return 2
    sys.argv = [module, *args.rest]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0


def _schemas(args: argparse.Namespace) -> int:
    from shared.contracts import docgen

    return docgen.main([args.docs])


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="inus", description=__doc__)
    parser.add_argument("--log-level", default="INFO", help="logging level (DEBUG, INFO, WARNING...)")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="start one service in the foreground")
    run.add_argument("service", choices=SERVICES)
    run.add_argument("rest", nargs=argparse.REMAINDER, help="arguments for the service")
    run.set_defaults(func=_run_service)

    schemas = sub.add_parser("schemas", help="write docs/schemas/*.json and docs/topics.md")
    schemas.add_argument("--docs", default="docs", help="docs folder")
    schemas.set_defaults(func=_schemas)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``inus`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    func: Command = args.func
    return func(args)


if __name__ == "__main__":
    raise SystemExit(main())
