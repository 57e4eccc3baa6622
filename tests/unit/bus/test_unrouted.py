"""Sending again what the broker routed to no one: only inside the window after a connect, with backoff."""

from __future__ import annotations

import threading
import time

from shared.bus.unrouted import FIRST_DELAY_S, LONGEST_DELAY_S, MAX_WAITING, Unrouted, backoff


def test_an_unrouted_message_inside_the_window_is_sent_again_and_outside_it_is_given_up() -> None:
    sent: list[tuple[str, bytes]] = []
    done = threading.Event()

    def resend(topic: str, payload: bytes) -> int:
        sent.append((topic, payload))
        done.set()
        return 7

    unrouted = Unrouted(resend, window_s=30.0)
    unrouted.connected()
    unrouted.acknowledged(1, None)  # delivered: nothing to do
    unrouted.acknowledged(2, ("inus/v1/x", b"payload"))
    assert done.wait(FIRST_DELAY_S + 2.0)
    assert sent == [("inus/v1/x", b"payload")] and unrouted.resent == 1 and unrouted.given_up == 0
    unrouted.stop(1.0)

    late = Unrouted(resend, window_s=0.05)
    late.connected()
    time.sleep(0.1)
    late.acknowledged(3, ("inus/v1/y", b"p"))
    assert late.given_up == 1 and late.pending() == 0


def test_the_delay_doubles_per_attempt_up_to_its_limit() -> None:
    assert [backoff(a) for a in range(3)] == [FIRST_DELAY_S, 2 * FIRST_DELAY_S, 4 * FIRST_DELAY_S]
    assert backoff(50) == LONGEST_DELAY_S


def test_a_message_unrouted_again_waits_longer_each_time() -> None:
    times: list[float] = []
    mids = iter(range(100, 200))

    def resend(topic: str, payload: bytes) -> int:
        times.append(time.monotonic())
        return next(mids)

    unrouted = Unrouted(resend, window_s=30.0)
    unrouted.connected()
    start = time.monotonic()
    unrouted.acknowledged(1, ("t", b""))
    for mid in (100, 101):
        deadline = time.monotonic() + 5
        while len(times) < mid - 99 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.05)  # the copy's id is recorded just after it is sent, as a PUBACK takes a round trip
        unrouted.acknowledged(mid, ("t", b""))  # the copy found no one either
    deadline = time.monotonic() + 5
    while len(times) < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    unrouted.stop(1.0)
    gaps = [b - a for a, b in zip([start, *times], times, strict=False)]
    assert len(gaps) == 3 and unrouted.resent == 3
    assert gaps[0] >= FIRST_DELAY_S * 0.9 and gaps[1] >= 2 * FIRST_DELAY_S * 0.9 and gaps[2] >= 4 * FIRST_DELAY_S * 0.9


def test_nothing_is_sent_again_before_a_connect_or_after_stop() -> None:
    unrouted = Unrouted(lambda _t, _p: 1, window_s=30.0)
    unrouted.acknowledged(1, ("t", b""))
    assert unrouted.given_up == 1 and unrouted.pending() == 0
    unrouted.connected()
    unrouted.stop(1.0)
    unrouted.acknowledged(2, ("t", b""))
    assert unrouted.given_up == 2 and unrouted.pending() == 0


def test_what_waits_to_be_sent_again_is_bounded() -> None:
    release = threading.Event()

    def resend(_topic: str, _payload: bytes) -> int:
        release.wait(5.0)  # hold the sender: on a slow machine it would otherwise empty the queue meanwhile
        return 1

    unrouted = Unrouted(resend, window_s=30.0)
    unrouted.connected()
    for mid in range(MAX_WAITING + 5):
        unrouted.acknowledged(mid, ("t", b""))
    waiting, given_up, sending = unrouted.pending(), unrouted.given_up, unrouted.resent
    release.set()
    unrouted.stop(1.0)
    assert waiting <= MAX_WAITING and sending <= 1 and given_up >= 4
    assert waiting + given_up + sending == MAX_WAITING + 5  # each message waits, is being sent, or was given up
