"""Generate the Mosquitto ACL file per role from the topic tree in ``shared.contracts.topics``.

Run ``python -m broker.make_acl --out FILE``. Every topic below comes from the tree's builders and
filters. Each user gets an explicit block: Mosquitto's ``pattern`` lines (``%u``) apply to every user,
so a read-only consumer named like an asset could publish into that asset's subtree; explicit blocks
give each user exactly its rules.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from broker.accounts import AccountSettings, Role
from broker.files import write_private
from shared.contracts import topics
from shared.contracts.topics import CommandKind, Filters

logger = logging.getLogger(__name__)

WILD = "+"
HEALTH_TOPIC = "$SYS/broker/uptime"


class Access(StrEnum):
    """Mosquitto ACL access keywords."""

    READ = "read"
    WRITE = "write"
    READWRITE = "readwrite"
    DENY = "deny"


@dataclass(frozen=True, slots=True)
class Rule:
    """One ``topic <access> <filter>`` line."""

    access: Access
    topic_filter: str

    def line(self) -> str:
        """The ACL file line."""
        return f"topic {self.access.value} {self.topic_filter}"


def level_filter(builder: Callable[..., str], *levels: str) -> str:
    """Call a topic builder with placeholder names and put ``levels`` (names or ``+``) in their places."""
    slots = [f"aclslot{i}" for i in range(len(levels))]
    parts = builder(*slots).split("/")
    for slot, level in zip(slots, levels, strict=True):
        if parts.count(slot) != 1:
            raise ValueError(f"builder {builder.__name__} does not put argument {slot} in exactly one level")
        parts[parts.index(slot)] = level if level == WILD else topics.check_name(level)
    return topics.validate_filter("/".join(parts))


def _commands(asset: str) -> list[str]:
    return [level_filter(lambda a, c, k=kind: topics.command(a, c, k), asset, WILD) for kind in CommandKind]


def _own(username: str) -> list[Rule]:
    """What every service and back end may write about itself: availability (and last will), status, dead letters."""
    return [
        Rule(Access.WRITE, level_filter(topics.service_availability, username, WILD)),
        Rule(Access.WRITE, level_filter(topics.service_status, username, WILD)),
        Rule(Access.WRITE, level_filter(topics.dead_letter, username)),
    ]


def asset_rules(asset: str) -> list[Rule]:
    """An asset publishes its own data and acks, and reads the commands for its own cameras only."""
    writes = [
        level_filter(topics.asset_status, asset),
        level_filter(topics.telemetry, asset),
        level_filter(topics.frames, asset, WILD),
        level_filter(topics.lidar_scans, asset, WILD),
        level_filter(topics.command_ack, asset, WILD),
    ]
    return [Rule(Access.WRITE, t) for t in writes] + [Rule(Access.READ, t) for t in _commands(asset)]


SOLE_PRODUCERS = {Filters.LOCALIZED: "localization", Filters.RECORDINGS: "ingest"}
"""Products only one service account may publish (the service name is its user name): localized objects
become stored objects, alerts and CoT, and recorded segments are what clips are cut from, so no other account
can forge them."""


def service_rules(service: str) -> list[Rule]:
    """A processing service relays asset data (ingest) and publishes products; it never sends commands."""
    readwrite = [
        Filters.ASSET_STATUS,
        Filters.TELEMETRY,
        Filters.FRAMES,
        Filters.LIDAR_SCANS,
        Filters.DETECTIONS,
        Filters.TRACKED,
        Filters.TRACKS,
    ]
    rules = [Rule(Access.READWRITE, t) for t in readwrite]
    rules += [
        Rule(Access.READWRITE if producer == service else Access.READ, t) for t, producer in SOLE_PRODUCERS.items()
    ]
    rules += [Rule(Access.READ, t) for t in (Filters.COMMANDS, Filters.SERVICE_AVAILABILITY, Filters.OBJECT_EVENTS)]
    rules += [Rule(Access.WRITE, t) for t in (Filters.OBSTACLES, Filters.COMMAND_ACKS)]
    return rules + _own(service)


def backend_rules(backend: str) -> list[Rule]:
    """The back end reads the whole tree (it is the system of record) and sends operator commands."""
    rules = [Rule(Access.READ, Filters.ALL)]
    rules += [Rule(Access.WRITE, Filters.commands(kind)) for kind in CommandKind]
    rules += [Rule(Access.WRITE, Filters.OBJECT_EVENTS), Rule(Access.WRITE, level_filter(topics.alerts, backend))]
    return rules + _own(backend)


def readonly_rules(_consumer: str) -> list[Rule]:
    """An external consumer reads the derived tree, not raw frames or LiDAR scans, and publishes nothing."""
    return [
        Rule(Access.READ, Filters.ALL),
        Rule(Access.DENY, Filters.FRAMES),
        Rule(Access.DENY, Filters.LIDAR_SCANS),
    ]


BRIDGED = (
    Filters.OBJECT_EVENTS,
    Filters.LOCALIZED,
    Filters.OBSTACLES,
    Filters.ASSET_STATUS,
    Filters.TELEMETRY,
    Filters.SERVICE_AVAILABILITY,
)
"""What a bridge reads: the derived products and the assets' state (availability also for its health check)."""


def bridge_rules(bridge: str) -> list[Rule]:
    """A bridge (the CoT bridge ``events``) reads what it forwards and writes only its own presence."""
    return [Rule(Access.READ, t) for t in BRIDGED] + _own(bridge)


RULES: dict[Role, Callable[[str], list[Rule]]] = {
    Role.ASSET: asset_rules,
    Role.SERVICE: service_rules,
    Role.BACKEND: backend_rules,
    Role.READONLY: readonly_rules,
    Role.BRIDGE: bridge_rules,
}


def acl_text(users: Iterable[tuple[str, Role]]) -> str:
    """The whole ACL file: the anonymous health probe's one topic, then a block per user."""
    lines = [
        "# Generated by broker/make_acl.py from shared/contracts/topics.py; do not edit.",
        "# Anonymous clients (only the local health listener admits them) may read the uptime only.",
        Rule(Access.READ, HEALTH_TOPIC).line(),
    ]
    for username, role in sorted(users):
        lines += ["", f"# {role.value}", f"user {username}"]
        lines += [rule.line() for rule in RULES[role](username)]
    return "\n".join(lines) + "\n"


def settings_users(settings: AccountSettings) -> list[tuple[str, Role]]:
    """(user name, role) for every configured account."""
    return [(name, role) for role, names in settings.by_role().items() for name in names]


def main(argv: list[str] | None = None) -> int:
    """Command line: write the ACL file for the users named in the environment."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="ACL file to write")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        users = settings_users(AccountSettings())
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    write_private(args.out, acl_text(users), mode=0o644)
    logger.info("wrote ACL for %d users to %s", len(users), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
