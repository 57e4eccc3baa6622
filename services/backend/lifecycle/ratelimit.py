"""Per-rule rate limits: at most so many alerts per rule and window; the rest grouped into one alert.

A rule is an alert kind with the zone (or, for asset alerts, the asset) it concerns. Within a window the
first ``max_alerts`` pass; later ones are held back, and when the window closes (at the rule's next alert
or the next sweep) one alert stands for them all, with their number in ``repeats`` and the newest one's
text, place and object.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from services.backend.lifecycle.rules import alert_id
from shared.contracts.events import Alert, Severity

RuleKey = tuple[str, str]
_RANK = {Severity.INFO: 0, Severity.WARNING: 1, Severity.CRITICAL: 2}


@dataclass
class _Window:
    start: float
    passed: int = 0
    held: list[Alert] = field(default_factory=list)


def rule_of(alert: Alert) -> RuleKey:
    """The rule an alert belongs to."""
    return alert.kind.value, alert.zone_id or alert.asset or ""


class RuleLimiter:
    """Rate limit and grouping of each rule's alerts (``window_s`` 0: no limit); by the wall clock."""

    def __init__(self, max_alerts: int, window_s: float) -> None:
        self.max_alerts = max_alerts
        self.window_s = window_s
        self._windows: dict[RuleKey, _Window] = {}
        self.held = 0
        """Alerts held back and grouped, in all (a metric)."""

    def admit(self, alerts: list[Alert], wall: float) -> list[Alert]:
        """The alerts to raise now: those within their rule's limit, and the groups of closed windows."""
        if self.window_s <= 0:
            return alerts
        out: list[Alert] = []
        for alert in alerts:
            key = rule_of(alert)
            window = self._windows.get(key)
            if window is None or wall - window.start >= self.window_s:
                if window is not None:
                    out += self._group(window)
                window = self._windows[key] = _Window(wall)
            if window.passed < self.max_alerts:
                window.passed += 1
                out.append(alert)
            else:
                window.held.append(alert)
                self.held += 1
        return out

    def flush(self, wall: float) -> list[Alert]:
        """The groups of every window that has closed."""
        out: list[Alert] = []
        for key, window in list(self._windows.items()):
            if wall - window.start >= self.window_s:
                del self._windows[key]
                out += self._group(window)
        return out

    def _group(self, window: _Window) -> list[Alert]:
        if not window.held:
            return []
        held, last = window.held, window.held[-1]
        severity = max((a.severity for a in held), key=_RANK.__getitem__)
        text = f"{len(held)} more {last.kind.value} alerts in {self.window_s:g} s (rate limit); newest: {last.message}"
        return [
            last.model_copy(
                update={
                    "id": alert_id(last.kind, "repeats", held[0].id),
                    "severity": severity,
                    "message": text[:500],
                    "repeats": len(held),
                }
            )
        ]
