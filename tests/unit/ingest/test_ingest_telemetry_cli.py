"""``inus telemetry FILE``: JSON lines out, damage named with its place, exit 0 / 1 / 2, quiet on a closed pipe."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

from services.ingest.telemetry_cli import run
from shared.contracts.telemetry import Telemetry
from shared.protocols.jsonl import dumps_jsonl
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import tlog_record
from shared.protocols.sample import to_unix_us
from tests.unit.ingest.ingest_media import T0, flight, write_tlog

ROOT = Path(__file__).resolve().parents[3]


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
    assert "flight.tlog: damage: " in err and "byte " in err
    assert "damaged part" in err.splitlines()[-1] and "samples read" in err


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


def test_positions_before_the_first_attitude_are_samples_and_exit_zero(tmp_path: Path) -> None:
    encoder = MavlinkEncoder()
    samples = flight("uav1", 2.0, rate_hz=5.0)
    data = bytearray()
    t0 = to_unix_us(T0)
    for i in range(5):  # an autopilot that sends positions before its first ATTITUDE
        frame = encoder.global_position_int(i * 100, lat_deg=38.1, lon_deg=23.78, alt_msl_m=370.0, relative_alt_m=0.0)
        data += tlog_record(frame, t0 + i * 100_000)
    for j, s in enumerate(samples):
        for frame in encoder.telemetry_frames(s, 500 + j * 200):
            data += tlog_record(frame, t0 + 500_000 + j * 200_000)
    path = tmp_path / "early.tlog"
    path.write_bytes(bytes(data))
    code, lines, err = cli(str(path))
    assert code == 0
    read = [Telemetry.model_validate_json(line) for line in lines]
    assert len(read) == 5 + len(samples)
    assert all(r.platform is None for r in read[:5]) and all(r.platform is not None for r in read[5:])
    assert "note: mavlink: byte 0: GLOBAL_POSITION_INT without a recent ATTITUDE; attitude unknown (and 4 more" in err
    assert err.splitlines()[-1].endswith(f"{len(read)} samples read; 1 note")


def test_closed_pipe_ends_quietly(tmp_path: Path) -> None:
    path = write_tlog(tmp_path / "flight.tlog", flight("uav1", 60.0, rate_hz=10.0))
    script = "import sys; from services.cli import main; raise SystemExit(main(sys.argv[1:]))"
    pipeline = subprocess.run(
        f"{sys.executable} -c '{script}' telemetry {path} | head -n 2",
        shell=True,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert len(pipeline.stdout.splitlines()) == 2
    assert "Traceback" not in pipeline.stderr and "BrokenPipe" not in pipeline.stderr, pipeline.stderr
