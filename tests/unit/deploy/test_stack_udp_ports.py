"""The stack's UDP ports: the described ones where free, moved where taken, and ingest's asset file moved along."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from services.ingest.assets_loader import load_assets
from services.stack.config import StackSettings
from services.stack.logs import PrefixedPrinter
from services.stack.stack import ASSETS_FILE_VARIABLE, REPO_ROOT, Endpoints, Stack
from services.stack.udp_ports import choose_udp_ports, free_udp_port, move_asset_ports, udp_port_free
from shared.media.udp import DatagramSource

DEMO_ASSETS = REPO_ROOT / "services/ingest/assets.demo.yaml"


@pytest.fixture
def taken_port() -> Iterator[int]:
    """A UDP port held by a socket as ingest binds one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("0.0.0.0", 0))
        yield int(sock.getsockname()[1])


def test_a_free_port_stays_and_a_taken_one_moves(taken_port: int) -> None:
    free = free_udp_port()
    ports = choose_udp_ports({"video": taken_port, "mavlink": free})
    assert ports.ports["mavlink"] == free and ports.ports["video"] != taken_port
    assert ports.moved == {taken_port: ports.ports["video"]}
    assert udp_port_free(ports.ports["video"]) and not udp_port_free(taken_port)
    assert ports.expand("127.0.0.1:{udp:video}") == f"127.0.0.1:{ports.ports['video']}"
    with pytest.raises(KeyError):
        ports.expand("{udp:nothing}")


def test_always_free_moves_every_port_to_distinct_ones() -> None:
    described = {"a": free_udp_port(), "b": free_udp_port(), "c": free_udp_port()}
    ports = choose_udp_ports(described, always_free=True)
    assert set(ports.moved) == set(described.values())
    assert len(set(ports.ports.values())) == 3


def test_a_unicast_port_ingest_holds_cannot_be_bound_twice() -> None:
    """Two receivers of one unicast port would split a stream between them: the second is refused."""
    first = DatagramSource("0.0.0.0", 0, timeout_s=0.2)
    try:
        assert not udp_port_free(first.port)
        with pytest.raises(OSError):
            DatagramSource("0.0.0.0", first.port, timeout_s=0.2)
    finally:
        first.close()


def test_the_moved_asset_file_listens_on_the_moved_ports_and_keeps_everything_else(tmp_path: Path) -> None:
    original = load_assets(DEMO_ASSETS).config
    described = {5600: 40100, 14550: 40101}
    moved = load_assets(move_asset_ports(DEMO_ASSETS, described, tmp_path)).config
    uav, mast = moved.assets
    assert uav.cameras[0].source.port == 40100  # type: ignore[union-attr]
    assert uav.telemetry.port == 40101  # type: ignore[union-attr]
    assert mast.cameras[0].source.port == 5602  # type: ignore[union-attr]
    for before, after in zip(original.assets, moved.assets, strict=True):
        assert before.model_copy(update={"cameras": [], "telemetry": None}) == after.model_copy(
            update={"cameras": [], "telemetry": None}
        )
    assert move_asset_ports(DEMO_ASSETS, {}, tmp_path) == DEMO_ASSETS


def test_relative_paths_in_a_moved_asset_file_still_point_at_their_files(tmp_path: Path) -> None:
    site = tmp_path / "site"
    site.mkdir()
    (site / "flight.tlog").write_bytes(b"")
    data = {
        "version": 1,
        "assets": [
            {
                "name": "uav1",
                "kind": "uav",
                "telemetry": {"kind": "tlog", "path": "flight.tlog"},
                "cameras": [{"name": "rgb", "source": {"kind": "mpegts_udp", "port": 5600}}],
            }
        ],
    }
    (site / "assets.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    copy = move_asset_ports(site / "assets.yaml", {5600: 40200}, tmp_path)
    written = yaml.safe_load(copy.read_text(encoding="utf-8"))
    assert written["assets"][0]["telemetry"]["path"] == str(site / "flight.tlog")
    assert written["assets"][0]["cameras"][0]["source"]["port"] == 40200


def test_a_started_stack_sends_the_simulated_assets_where_its_ingest_listens(tmp_path: Path) -> None:
    settings = StackSettings(mqtt_url=None, mongo_uri=None, tak_url=None, free_udp_ports=True)
    stack = Stack(settings, PrefixedPrinter(color=False))
    stack.udp = choose_udp_ports(stack._described_udp, always_free=True)
    endpoints = Endpoints("mqtt://127.0.0.1:1", "mongodb://127.0.0.1:2")
    specs = {c.name: stack._child_spec(c, endpoints, tmp_path) for c in settings.children if c.env}
    env = {name: spec.env for name, spec in specs.items() if spec is not None}
    assets = load_assets(Path(env["ingest"][ASSETS_FILE_VARIABLE])).config
    by_name = {a.name: a for a in assets.assets}
    uav_video = by_name["uav1"].cameras[0].source.port  # type: ignore[union-attr]
    uav_mavlink = by_name["uav1"].telemetry.port  # type: ignore[union-attr]
    mast_video = by_name["mast1"].cameras[0].source.port  # type: ignore[union-attr]
    assert env["sim-uav1"]["INUS_SIM_WORLD_VIDEO_UDP"] == f"127.0.0.1:{uav_video}"
    assert env["sim-uav1"]["INUS_SIM_WORLD_MAVLINK_UDP"] == f"127.0.0.1:{uav_mavlink}"
    assert env["sim-mast1"]["INUS_SIM_WORLD_VIDEO_UDP"] == f"127.0.0.1:{mast_video}"
    assert {uav_video, uav_mavlink, mast_video}.isdisjoint({5600, 5602, 14550})
