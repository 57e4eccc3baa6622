"""``python -m evaluation KIND ...`` (the same as ``inus eval KIND ...``)."""

from evaluation.cli import main

raise SystemExit(main())
