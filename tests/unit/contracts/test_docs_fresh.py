"""The committed JSON Schemas and docs/topics.md are what the contracts generate (run `make schemas`)."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema

from shared.contracts import docgen
from shared.contracts.examples import COMMAND_EXAMPLES, EXAMPLES

DOCS = Path(__file__).resolve().parents[3] / "docs"


def test_generated_docs_are_committed_and_fresh() -> None:
    stale = [rel for rel, text in docgen.generated_files().items() if _read(DOCS / rel) != text]
    assert not stale, f"stale or missing generated docs, run `make schemas`: {stale}"


def test_no_orphan_schema_files() -> None:
    expected = {rel.removeprefix("schemas/") for rel in docgen.generated_files() if rel.startswith("schemas/")}
    present = {p.name for p in (DOCS / "schemas").glob("*.json")}
    assert present == expected


def test_examples_validate_against_the_published_schemas() -> None:
    for message in [*EXAMPLES.values(), *COMMAND_EXAMPLES.values()]:
        schema = json.loads((DOCS / "schemas" / f"{type(message).__name__}.json").read_text())
        jsonschema.validate(json.loads(message.to_json()), schema)


def _read(path: Path) -> str | None:
    return path.read_text(encoding="utf-8") if path.exists() else None
