"""Strict readers for the fields of a decoded JSON object: each failure names the field."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

from contract.errors import ContractError

MAX_SEQ = 2**53 - 1  # the largest integer every JSON reader holds exactly (IEEE double)


def require(obj: Mapping[str, Any], name: str, key: str | None = None) -> Any:
    """obj[key] (default: obj[name]); a missing key is reported under its full `name`."""
    key = name if key is None else key
    if key not in obj:
        raise ContractError(f"missing field {name!r}")
    return obj[key]


def finite(value: Any, name: str, *, low: float = -math.inf, high: float = math.inf) -> float:
    # bool is an int in Python, but `true` is no number in a payload; "1.5" is text, null nothing.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ContractError(f"field {name!r} must be a number, got {_kind(value)}")
    try:
        number = float(value)
    except OverflowError:  # a JSON integer of hundreds of digits has no float
        raise ContractError(
            f"field {name!r} is too large for a number ({_digits(value)} digits)"
        ) from None
    if not math.isfinite(number):
        raise ContractError(f"field {name!r} must be finite, got {value!r}")
    if not low <= number <= high:
        raise ContractError(f"field {name!r} = {number} is outside [{low}, {high}]")
    return number


def integer(value: Any, name: str, *, low: int = 0, high: int = MAX_SEQ) -> int:
    """An integer in [low, high]; the default high keeps it exact as a JSON number (< 2**53)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ContractError(f"field {name!r} must be an integer, got {_kind(value)}")
    if not low <= value <= high:
        shown = value if abs(value) < 10**30 else f"<{_digits(value)}-digit integer>"
        raise ContractError(f"field {name!r} = {shown} is outside [{low}, {high}]")
    return value


def text(value: Any, name: str, *, choices: Sequence[str] | None = None, max_len: int = 200) -> str:
    if not isinstance(value, str) or len(value) > max_len:
        raise ContractError(f"field {name!r} must be a string of at most {max_len} characters")
    if choices is not None and value not in choices:
        raise ContractError(f"field {name!r} = {value!r} is not one of {tuple(choices)}")
    return value


def flag(value: Any, name: str) -> bool:
    if not isinstance(value, bool):
        raise ContractError(f"field {name!r} must be true or false, got {value!r}")
    return value


def named_vector(value: Any, name: str, names: Sequence[str]) -> tuple[float, ...]:
    """An object {name: number} with exactly the given names, returned in their order."""
    if not isinstance(value, Mapping):
        raise ContractError(f"field {name!r} must be an object with keys {tuple(names)}")
    extra = set(value) - set(names)
    if extra:
        raise ContractError(f"field {name!r} has unknown keys {sorted(extra)}")
    return tuple(finite(require(value, f"{name}.{k}", k), f"{name}.{k}") for k in names)


def matrix(
    value: Any, name: str, cols: int, *, max_rows: int = 1000
) -> tuple[tuple[float, ...], ...]:
    """A list of rows of `cols` finite numbers."""
    if not isinstance(value, list) or len(value) > max_rows:
        raise ContractError(f"field {name!r} must be a list of at most {max_rows} rows")
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != cols:
            raise ContractError(f"field {name!r}[{i}] must be a list of {cols} numbers")
        rows.append(tuple(finite(v, f"{name}[{i}]") for v in row))
    return tuple(rows)


def plain_json(value: Any, name: str, *, max_items: int = 1_000_000) -> Any:
    """Check a free-form JSON value (e.g. config changes): every number finite and, if an
    integer, exact in a double; refused otherwise, so no reader meets an OverflowError later."""
    pending: list[tuple[Any, str]] = [(value, name)]
    seen = 0
    while pending:  # iterative: a deeply nested value must not exhaust the stack
        item, where = pending.pop()
        seen += 1
        if seen > max_items:
            raise ContractError(f"field {name!r} has more than {max_items} values")
        if isinstance(item, Mapping):
            pending.extend((v, f"{where}.{str(k)[:40]}") for k, v in item.items())
        elif isinstance(item, list | tuple):
            pending.extend((v, f"{where}[{i}]") for i, v in enumerate(item))
        elif isinstance(item, bool) or item is None or isinstance(item, str):
            continue
        elif isinstance(item, int):
            if abs(item) > MAX_SEQ:
                raise ContractError(f"field {where!r} is too large: {_kind(item)}")
        elif isinstance(item, float):
            if not math.isfinite(item):
                raise ContractError(f"field {where!r} must be finite, got {item!r}")
        else:
            raise ContractError(f"field {where!r} is not JSON: {type(item).__name__}")
    return value


def _kind(value: Any) -> str:
    """How a refused value is named in an error: short, whatever its size."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"{_digits(value)}-digit integer" if abs(value) >= 10**30 else str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return f"text {value[:20]!r}"
    return type(value).__name__


def _digits(value: int) -> int:
    # bit_length avoids str(), which itself fails beyond Python's 4300-digit limit.
    magnitude = abs(value)
    digits = max(1, int(magnitude.bit_length() * math.log10(2)) + 1)
    return digits - 1 if digits > 1 and magnitude < 10 ** (digits - 1) else digits


_RUN_ID = re.compile(r"[A-Za-z0-9_-]{0,64}")


def run_id(value: Any, name: str = "run") -> str:
    """A run id: up to 64 of [A-Za-z0-9_-]; "" means "not given" (a writer from before run ids)."""
    if not isinstance(value, str) or not _RUN_ID.fullmatch(value):
        raise ContractError(f"field {name!r} must be a run id: up to 64 letters, digits, '_', '-'")
    return value
