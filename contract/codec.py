"""Encode/decode contract messages as versioned JSON, with the Zenoh encoding each declares.

orjson is used when installed (a 61-step plan: ~0.03 ms instead of ~0.4 ms with the stdlib, at
every sample); without it the stdlib json gives the same bytes' meaning and the same errors."""

from __future__ import annotations

import json
import math
from typing import Any, TypeVar

try:
    import orjson
except ImportError:  # pragma: no cover - the stdlib path is the reference
    orjson = None

from contract.errors import ContractError
from contract.messages import MESSAGE_TYPES

VERSION = 1
MAX_PAYLOAD_BYTES = 1 << 20  # a 60-step plan is ~10 kB; anything near this size is garbage
T = TypeVar("T")

_BY_TYPE: dict[str, type] = {cls.TYPE: cls for cls in MESSAGE_TYPES}


def encoding(cls: type) -> str:
    """The Zenoh encoding string to declare for a message type (MIME plus schema)."""
    return f"application/json;tractor-sil/{cls.TYPE}/v{VERSION}"


def encode(message: Any) -> bytes:
    payload = {"type": message.TYPE, "version": VERSION, **message.to_payload()}
    # A NaN must never leave a component looking like a number (orjson would write null).
    if not _all_finite(payload):
        raise ContractError(f"cannot encode {message.TYPE}: non-finite number in payload")
    if orjson is not None:
        return orjson.dumps(payload)
    return json.dumps(payload, allow_nan=False, separators=(",", ":")).encode()


def _all_finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_all_finite(v) for v in value.values())
    if isinstance(value, list | tuple):
        return all(_all_finite(v) for v in value)
    return True


def decode(data: bytes | bytearray | memoryview, expected: type[T]) -> T:
    """Parse a payload of the expected type; anything else raises ContractError with the reason."""
    obj = _parse(bytes(data))
    kind = obj.get("type")
    if kind != expected.TYPE:  # type: ignore[attr-defined]
        raise ContractError(f"expected a {expected.TYPE!r} payload, got type {kind!r}")  # type: ignore[attr-defined]
    version = obj.get("version")
    if version != VERSION or isinstance(version, bool) or not isinstance(version, int):
        shown = version if isinstance(version, int | float | str | None) else type(version).__name__
        raise ContractError(
            f"unsupported {kind} version {str(shown)[:20]}; this side speaks {VERSION}"
        )
    unknown = set(obj) - {"type", "version"} - expected.FIELDS  # type: ignore[attr-defined]
    if unknown:
        names = sorted(str(k)[:40] for k in unknown)[:5]
        raise ContractError(f"{kind} payload has unknown field(s) {names}")
    return expected.from_payload(obj)  # type: ignore[attr-defined,no-any-return]


def _parse(data: bytes) -> dict[str, Any]:
    if len(data) > MAX_PAYLOAD_BYTES:
        raise ContractError(f"payload of {len(data)} bytes exceeds {MAX_PAYLOAD_BYTES}")
    if orjson is not None:
        try:
            obj = orjson.loads(data)
        except orjson.JSONDecodeError:
            obj = None  # the stdlib parse below says precisely what is wrong
        else:
            if not isinstance(obj, dict):
                raise ContractError("payload must be a JSON object")
            return obj
    try:
        obj = json.loads(data.decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ContractError(f"payload is not valid UTF-8 JSON: {exc}") from exc
    except ValueError as exc:  # an integer beyond Python's digit limit (4300) fails while parsing
        raise ContractError(
            f"payload has a number that cannot be read: {_first_line(exc)}"
        ) from exc
    if not isinstance(obj, dict):
        raise ContractError("payload must be a JSON object")
    return obj


def _reject_constant(name: str) -> float:
    # Python's json accepts NaN/Infinity literals; the contract does not.
    raise ContractError(f"non-finite number {name} in payload")


def _first_line(exc: BaseException) -> str:
    text = str(exc).splitlines()[0].split(";")[0] if str(exc) else type(exc).__name__
    return text[:120]
