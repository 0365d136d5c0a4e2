"""The Zenoh callbacks' inbox: bounded, never blocking, oldest dropped when full, waits that end."""

from __future__ import annotations

import threading
import time

import pytest

from contract.mailbox import Mailbox


def test_maxlen_below_1_is_refused() -> None:
    with pytest.raises(ValueError, match="maxlen"):
        Mailbox(0)
    assert len(Mailbox(1)) == 0


def test_put_drops_the_oldest_when_full_and_counts_it() -> None:
    box: Mailbox[int] = Mailbox(3)
    for i in range(3):
        box.put(i)
    assert box.dropped == 0 and len(box) == 3  # filling up drops nothing
    box.put(3)
    box.put(4)
    assert box.dropped == 2 and box.get_all(0.0) == [2, 3, 4]


def test_offer_refuses_when_full_and_changes_nothing() -> None:
    box: Mailbox[int] = Mailbox(2)
    assert box.offer(1) and box.offer(2)
    assert not box.offer(3)
    assert box.dropped == 0 and box.get_all(0.0) == [1, 2]


def test_get_returns_oldest_first_then_none_after_its_timeout() -> None:
    box: Mailbox[str] = Mailbox()
    box.put("a")
    box.put("b")
    assert (box.get(0.0), box.get(0.0)) == ("a", "b")
    started = time.monotonic()
    assert box.get(0.05) is None and box.get_all(0.05) == []
    assert time.monotonic() - started >= 0.1 - 1e-3  # both waited their full timeout


def test_a_waiting_get_wakes_on_put() -> None:
    box: Mailbox[int] = Mailbox()
    got: list[int | None] = []
    waiter = threading.Thread(target=lambda: got.append(box.get(30.0)))
    waiter.start()
    box.put(7)
    waiter.join(30.0)
    assert got == [7]
