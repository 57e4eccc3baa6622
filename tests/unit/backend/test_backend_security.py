"""Password hashing, token digests and login rate limits."""

from __future__ import annotations

from xml.etree import ElementTree

import pytest

from services.backend.security.depth import TooDeep, check_xml_depth, json_depth, load_json
from services.backend.security.passwords import hash_password, verify_password, weakness
from services.backend.security.principals import Principal, Role, TokenCache
from services.backend.security.ratelimit import Backoff
from services.backend.security.tokens import PREFIX, digest, new_token


def test_password_hash_is_salted_and_verifies() -> None:
    first, second = hash_password("correct horse battery"), hash_password("correct horse battery")
    assert first != second and first.startswith("scrypt$")
    assert "correct horse" not in first
    assert verify_password("correct horse battery", first)
    assert not verify_password("correct horse batterY", first)
    assert not verify_password("anything", None)
    assert not verify_password("anything", "md5$abc")
    assert not verify_password("anything", "scrypt$garbage")


@pytest.mark.parametrize(
    ("password", "problem"),
    [("", "empty"), ("short", "shorter"), ("password123", "default"), ("admin-is-the-boss-1", "user name")],
)
def test_weak_passwords_are_named(password: str, problem: str) -> None:
    reason = weakness("admin", password, 8)
    assert reason is not None and problem in reason


def test_strong_password_accepted() -> None:
    assert weakness("admin", "tangerine-orbit-42", 12) is None


def test_tokens_are_random_and_stored_as_digests() -> None:
    token = new_token()
    assert token.startswith(PREFIX) and len(token) > 40 and token != new_token()
    assert digest(token) == digest(token) and len(digest(token)) == 64 and token not in digest(token)


def test_backoff_doubles_after_the_free_failures_and_is_forgotten() -> None:
    now = [0.0]
    backoff = Backoff(3, 1.0, 8.0, 60.0, clock=lambda: now[0])
    for _ in range(2):
        backoff.fail("u")
        assert backoff.retry_after("u") == 0
    backoff.fail("u")
    assert backoff.retry_after("u") == pytest.approx(1.0)
    assert backoff.retry_after("other") == 0
    waits = []
    for _ in range(5):
        now[0] += backoff.retry_after("u")
        assert backoff.retry_after("u") == 0
        backoff.fail("u")
        waits.append(backoff.retry_after("u"))
    assert waits == pytest.approx([2.0, 4.0, 8.0, 8.0, 8.0])
    now[0] += 8.0 + 59.0
    assert backoff.retry_after("u") == 0
    backoff.fail("u")
    assert backoff.retry_after("u") == pytest.approx(8.0)  # waiting out a back-off does not reset the count
    now[0] += 8.0 + 61.0
    backoff.fail("u")
    assert backoff.retry_after("u") == 0  # forgotten: a quiet key starts again with its free failures


def test_backoff_success_clears_and_keys_stay_bounded() -> None:
    now = [0.0]
    backoff = Backoff(1, 1.0, 10.0, 5.0, clock=lambda: now[0], max_keys=10)
    backoff.fail("u")
    assert backoff.retry_after("u") == pytest.approx(1.0)
    backoff.clear("u")
    assert backoff.retry_after("u") == 0
    for i in range(10):
        backoff.fail(("old", i))
    now[0] = 100.0
    backoff.fail("new")
    assert len(backoff) == 1
    for _ in range(2000):
        backoff.fail("many")
    assert backoff.retry_after("many") == pytest.approx(10.0)


def test_roles_rank_and_token_cache() -> None:
    officer = Principal("o", Role.OFFICER, "session", "d1")
    assert officer.may(Role.VIEWER) and officer.may(Role.OFFICER) and not officer.may(Role.ADMIN)
    cache = TokenCache(60)
    cache.put("d1", officer)
    assert cache.get("d1") is officer
    cache.drop("d1")
    assert cache.get("d1") is None
    off = TokenCache(0)
    off.put("d1", officer)
    assert off.get("d1") is None


@pytest.mark.parametrize(
    ("text", "depth"),
    [(b"1", 0), (b"[]", 1), (b'{"a": [1, {"b": []}]}', 4), (b'["[[[[", "\\"{{", [[]]]', 3), (b'"]]]]"', 0)],
)
def test_json_depth_ignores_brackets_in_strings(text: bytes, depth: int) -> None:
    assert json_depth(text) == depth


def test_deep_json_and_xml_are_refused_before_anything_recurses() -> None:
    assert load_json(b"[" * 4 + b"]" * 4, limit=4) == [[[[]]]]
    with pytest.raises(TooDeep, match="deeper than 4 levels"):
        load_json(b"[" * 5 + b"]" * 5, limit=4)
    with pytest.raises(TooDeep):
        load_json(b"[" * 200_000 + b"]" * 200_000)
    assert load_json(b'{"k": "' + b"[" * 1000 + b'"}') == {"k": "[" * 1000}  # brackets in a string do not nest
    root = ElementTree.fromstring(b"<a>" * 4 + b"</a>" * 4)
    check_xml_depth(root, limit=4)
    with pytest.raises(TooDeep):
        check_xml_depth(ElementTree.fromstring(b"<a>" * 5 + b"</a>" * 5), limit=4)
