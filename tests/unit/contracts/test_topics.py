"""The topic tree: builders, filters and the parser agree, and bad names or filters are refused."""

from __future__ import annotations

import paho.mqtt.client as mqtt
import pytest

from shared.contracts import topics
from shared.contracts.registry import COMMAND_PATTERN, TOPICS
from shared.contracts.topics import CommandKind, Filters, TopicKind

BUILT = {
    TopicKind.SERVICE_AVAILABILITY: topics.service_availability("detection", "w1"),
    TopicKind.ASSET_STATUS: topics.asset_status("uav1"),
    TopicKind.TELEMETRY: topics.telemetry("uav1"),
    TopicKind.FRAMES: topics.frames("uav1", "rgb"),
    TopicKind.DETECTIONS: topics.detections("uav1", "rgb"),
    TopicKind.TRACKED: topics.tracked("uav1", "rgb"),
    TopicKind.TRACKS: topics.tracks("uav1", "rgb"),
    TopicKind.LOCALIZED: topics.localized("uav1", "rgb"),
    TopicKind.COMMAND_ACK: topics.command_ack("uav1", "rgb"),
    TopicKind.LIDAR_SCANS: topics.lidar_scans("usv1", "lidar"),
    TopicKind.OBSTACLES: topics.obstacles("harbour"),
    TopicKind.DEAD_LETTER: topics.dead_letter("detection"),
}
FILTERS = {
    TopicKind.SERVICE_AVAILABILITY: Filters.SERVICE_AVAILABILITY,
    TopicKind.ASSET_STATUS: Filters.ASSET_STATUS,
    TopicKind.TELEMETRY: Filters.TELEMETRY,
    TopicKind.FRAMES: Filters.FRAMES,
    TopicKind.DETECTIONS: Filters.DETECTIONS,
    TopicKind.TRACKED: Filters.TRACKED,
    TopicKind.TRACKS: Filters.TRACKS,
    TopicKind.LOCALIZED: Filters.LOCALIZED,
    TopicKind.COMMAND_ACK: Filters.COMMAND_ACKS,
    TopicKind.LIDAR_SCANS: Filters.LIDAR_SCANS,
    TopicKind.OBSTACLES: Filters.OBSTACLES,
    TopicKind.DEAD_LETTER: Filters.DEAD_LETTER,
}


@pytest.mark.parametrize("kind", list(BUILT))
def test_builder_parses_back_to_its_kind(kind: TopicKind) -> None:
    assert topics.parse(BUILT[kind]).kind is kind


@pytest.mark.parametrize("kind", list(BUILT))
def test_each_filter_matches_its_topic_and_no_other(kind: TopicKind) -> None:
    for other, topic in BUILT.items():
        assert mqtt.topic_matches_sub(FILTERS[kind], topic) is (other is kind), (kind, other)


def test_registry_patterns_are_the_builders() -> None:
    names = {"asset": "a1", "camera": "c1", "service": "s1", "instance": "i1", "sensor": "l1", "group": "g1"}
    for kind, spec in TOPICS.items():
        parsed = topics.parse(spec.pattern.format(**names))
        assert parsed.kind is kind
    for kind in CommandKind:
        topic = COMMAND_PATTERN.format(**names, command=kind.value)
        assert topic == topics.command("a1", "c1", kind)
        assert topics.parse(topic).command is kind


def test_parse_returns_the_names() -> None:
    parsed = topics.parse(topics.command("uav-7", "thermal_0", CommandKind.TRACK_START))
    assert (parsed.asset, parsed.camera, parsed.command) == ("uav-7", "thermal_0", CommandKind.TRACK_START)
    assert mqtt.topic_matches_sub(Filters.commands("track_start"), topics.command("x", "y", "track_start"))
    assert not mqtt.topic_matches_sub(Filters.commands("zoom"), topics.command("x", "y", "track_start"))


@pytest.mark.parametrize("bad", ["", "a/b", "+", "#", "a b", "x" * 65, "é", "a\x00"])
def test_bad_names_are_refused(bad: str) -> None:
    with pytest.raises(topics.TopicError):
        topics.telemetry(bad)


@pytest.mark.parametrize(
    "topic",
    [
        "inus/v2/assets/a/telemetry",
        "other/v1/assets/a/telemetry",
        "inus/v1/assets/a/unknown",
        "inus/v1/assets/a/cameras/c/commands/selfdestruct",
        "inus/v1/assets//telemetry",
        "inus/v1/assets/a/telemetry/extra",
        "inus/v1",
    ],
)
def test_topics_outside_the_tree_are_refused(topic: str) -> None:
    with pytest.raises(topics.TopicError):
        topics.parse(topic)


def test_filter_validation_follows_mqtt_rules() -> None:
    assert topics.validate_filter("inus/v1/+/x/#") == "inus/v1/+/x/#"
    for bad in ["inus/v1/a+/x", "inus/#/x", "inus/v1/x#", ""]:
        with pytest.raises(topics.TopicError):
            topics.validate_filter(bad)
    for bad in ["inus/v1/+/x", "inus/v1/#", "elsewhere/x", "inus/v1//x"]:
        with pytest.raises(topics.TopicError):
            topics.validate_publish_topic(bad)


def test_shared_subscription_wraps_a_valid_filter() -> None:
    assert topics.shared("detectors", Filters.FRAMES) == f"$share/detectors/{Filters.FRAMES}"
    with pytest.raises(topics.TopicError):
        topics.shared("bad/group", Filters.FRAMES)


def test_every_kind_is_declared_once_in_the_tree_and_described_in_the_registry() -> None:
    assert set(topics.TREE) == set(TopicKind)
    assert set(TOPICS) == set(TopicKind) - {TopicKind.COMMAND}
    assert len(set(topics.TREE.values())) == len(topics.TREE)
    for kind, spec in TOPICS.items():
        assert spec.pattern == f"inus/v1/{topics.TREE[kind]}"


def test_a_topic_takes_exactly_its_levels() -> None:
    assert (
        topics.topic(TopicKind.TELEMETRY, asset="uav1") == topics.telemetry("uav1") == "inus/v1/assets/uav1/telemetry"
    )
    with pytest.raises(topics.TopicError, match="takes the levels"):
        topics.topic(TopicKind.TELEMETRY)
    with pytest.raises(topics.TopicError, match="takes the levels"):
        topics.topic(TopicKind.TELEMETRY, asset="uav1", camera="rgb")
    with pytest.raises(ValueError):
        topics.command("uav1", "rgb", "self_destruct")


def test_a_filter_fills_the_levels_given_and_wildcards_the_rest() -> None:
    assert topics.topic_filter(TopicKind.DETECTIONS, asset="uav1") == "inus/v1/assets/uav1/cameras/+/detections"
    assert topics.topic_filter(TopicKind.COMMAND, command="zoom") == Filters.commands(CommandKind.ZOOM)
    assert Filters.camera("uav1", "rgb", "acks") == topics.command_ack("uav1", "rgb")
    with pytest.raises(topics.TopicError, match="no camera topic"):
        Filters.camera("uav1", "rgb", "commands")
    with pytest.raises(topics.TopicError, match="has no level"):
        topics.topic_filter(TopicKind.ALERTS, asset="uav1")
