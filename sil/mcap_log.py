"""One MCAP file per run: every topic a JSON channel with a JSON schema, so Foxglove opens it.

Log time is sim time (lockstep runs replay at the pace the vehicle drove, not the pace we solved)."""

from __future__ import annotations

import json
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer


class McapLog:
    def __init__(self, path: Path) -> None:
        self.path = path
        self._file = path.open("wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="tractor-sil")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._lock = threading.Lock()  # Zenoh and CAN recorders write from their own threads
        self._sequence = 0
        self.messages = 0
        self.error: OSError | None = None

    def write(self, topic: str, schema_name: str, message: Mapping[str, Any], t_sim: float) -> None:
        """Record one JSON message at sim time t_sim [s]."""
        data = json.dumps(message, allow_nan=False, separators=(",", ":")).encode()
        stamp = max(0, round(t_sim * 1e9))
        with self._lock:
            if self._file.closed:
                return
            channel = self._channel(topic, schema_name, message)
            self._sequence += 1
            self._writer.add_message(channel, stamp, data, stamp, self._sequence)
            self.messages += 1

    def write_raw(self, topic: str, payload: bytes, t_sim: float) -> bool:
        """Record a payload that is already a JSON object (False, and nothing written, if not).

        Only a topic's first payload is parsed, for its schema."""
        stamp = max(0, round(t_sim * 1e9))
        with self._lock:
            if self._file.closed:
                return False
            if topic not in self._channels:
                try:
                    example = json.loads(payload)
                except ValueError:
                    return False
                if not isinstance(example, dict):
                    return False
                self._channel(topic, str(example.get("type", topic)), example)
            elif not payload.startswith(b"{"):
                return False
            self._sequence += 1
            self._writer.add_message(self._channels[topic], stamp, payload, stamp, self._sequence)
            self.messages += 1
        return True

    def _channel(self, topic: str, schema_name: str, example: Mapping[str, Any]) -> int:
        if topic not in self._channels:
            if schema_name not in self._schemas:
                schema = json.dumps(_schema_of(schema_name, example)).encode()
                self._schemas[schema_name] = self._writer.register_schema(
                    schema_name, "jsonschema", schema
                )
            self._channels[topic] = self._writer.register_channel(
                topic, "json", self._schemas[schema_name]
            )
        return self._channels[topic]

    def abandon(self, exc: OSError) -> None:
        """After a write failure: stop writing; what reached the disk stays there."""
        with self._lock:
            self.error = self.error or exc
            self._close_file()

    def close(self) -> None:
        with self._lock:
            if self._file.closed:
                return
            try:
                self._writer.finish()
            except OSError as exc:
                self.error = self.error or exc
            finally:
                self._close_file()

    def _close_file(self) -> None:
        try:
            self._file.close()  # flushes: may fail on a full disk, and then stays closed
        except OSError as exc:
            self.error = self.error or exc

    def __enter__(self) -> McapLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _schema_of(name: str, example: Mapping[str, Any]) -> dict[str, Any]:
    """A JSON schema from the first message's shape (numbers, strings, nested objects, lists)."""
    return {"title": name, **_type_of(example)}


def _type_of(value: Any) -> dict[str, Any]:
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int | float):
        return {"type": "number"}
    if isinstance(value, str):
        return {"type": "string"}
    if isinstance(value, Mapping):
        return {"type": "object", "properties": {k: _type_of(v) for k, v in value.items()}}
    if isinstance(value, list | tuple):
        return {"type": "array", "items": _type_of(value[0]) if value else {}}
    return {}
