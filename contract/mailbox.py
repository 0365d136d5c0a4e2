"""A bounded, interruptible inbox for Zenoh callbacks.

Zenoh's own channel handlers block in `recv()` with no timeout, and undeclaring the subscriber
while a thread waits there fails ("Already borrowed"), so a worker could never be stopped. A
Zenoh callback that only appends here never blocks and never calls back into Zenoh; the worker
waits with a timeout. When full, the oldest item is dropped (stale data is worth least)."""

from __future__ import annotations

import threading
from collections import deque
from typing import Generic, TypeVar

T = TypeVar("T")


class Mailbox(Generic[T]):
    def __init__(self, maxlen: int = 64) -> None:
        if maxlen < 1:
            raise ValueError("Mailbox maxlen must be >= 1")
        self._items: deque[T] = deque(maxlen=maxlen)
        self._ready = threading.Condition()
        self.dropped = 0

    def put(self, item: T) -> None:
        """Never blocks: safe to call from a Zenoh callback."""
        with self._ready:
            if len(self._items) == self._items.maxlen:
                self.dropped += 1
            self._items.append(item)
            self._ready.notify()

    def offer(self, item: T) -> bool:
        """Never blocks: add the item unless full (then False, nothing dropped, nothing added)."""
        with self._ready:
            if len(self._items) == self._items.maxlen:
                return False
            self._items.append(item)
            self._ready.notify()
            return True

    def get(self, timeout: float) -> T | None:
        """The oldest item, or None after `timeout` seconds without one."""
        with self._ready:
            if not self._items and not self._ready.wait_for(lambda: bool(self._items), timeout):
                return None
            return self._items.popleft()

    def get_all(self, timeout: float) -> list[T]:
        """Everything waiting, oldest first (empty after `timeout` seconds without any)."""
        with self._ready:
            if not self._items and not self._ready.wait_for(lambda: bool(self._items), timeout):
                return []
            items = list(self._items)
            self._items.clear()
            return items

    def __len__(self) -> int:
        with self._ready:
            return len(self._items)
