"""``inus telemetry FILE``: JSON lines out, damage named with its place, exit 0 / 1 / 2."""

from __future__ import annotations

import io
import json
from pathlib import Path

from services.ingest.telemetry_cli import run
from shared.contracts.telemetry import Telemetry
from shared.protocols.jsonl import dumps_jsonl
from tests.unit.ingest.ingest_media import flight, write_tlog


def cli(*argv: str) -> tuple[int, list[str], str]:
    out, err = io.StringIO(), io.StringIO()
    code = run(list(argv), out, err)
    return code, out.getvalue().splitlines(), err.getvalue()


def test_tlog_prints_every_sample(tmp_path: Path) -> None:
    samples = flight("uav1", 2.0, rate_hz=5.0)
    path = write_tlog(tmp_path / "flight.tlog", samples)
    code, lines, err = cli(str(path), "--asset", "uav1")
    assert code == 0 and err == ""
    read = [Telemetry.model_validate_json(line) for line in lines]
    assert len(read) == len(samples)
    assert [r.sample_time for r in read] == [s.sample_time for s in samples]
    assert abs(read[3].position.lat - samples[3].position.lat) < 1e-6


def test_damaged_tlog_names_the_byte_and_keeps_readable_samples(tmp_path: Path) -> None:
    path = write_tlog(tmp_path / "flight.tlog", flight("uav1", 2.0, rate_hz=5.0))
    data = bytearray(path.read_bytes())
    data[400:420] = b"\xaa" * 20
    path.write_bytes(bytes(data))
    code, lines, err = cli(str(path))
    assert code == 1
    assert 0 < len(lines) <= 11
    assert "flight.tlog: " in err and "byte " in err
    assert "samples read" in err


def test_jsonl_bad_line_is_named(tmp_path: Path) -> None:
    samples = flight("uav1", 0.4, rate_hz=5.0)
    text = dumps_jsonl(samples).decode().splitlines()
    text.insert(1, '{"asset": "uav1", "oops": 1}')
    path = tmp_path / "t.jsonl"
    path.write_text("\n".join(text) + "\n")
    code, lines, err = cli(str(path))
    assert code == 1 and len(lines) == len(samples)
    assert "line 2" in err
    assert json.loads(lines[0])["asset"] == "uav1"


def test_unknown_format_and_missing_file_are_unreadable(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x01\x02\x03 not telemetry" * 10)
    code, lines, err = cli(str(junk))
    assert code == 2 and not lines and "unrecognised telemetry format" in err
    code, _, err = cli(str(tmp_path / "absent.tlog"))
    assert code == 2 and "cannot read" in err
