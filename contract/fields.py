"""Strict readers for the fields of a decoded JSON object: each failure names the field."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from contract.errors import ContractError

MAX_SEQ = 2**53  # exact in a JSON number (IEEE double)


def require(obj: Mapping[str, Any], name: str, key: str | None = None) -> Any:
    """obj[key] (default: obj[name]); a missing key is reported under its full `name`."""
    key = name if key is None else key
    if key not in obj:
        raise ContractError(f"missing field {name!r}")
    return obj[key]


def finite(value: Any, name: str, *, low: float = -math.inf, high: float = math.inf) -> float:
    # bool is an int in Python, but `true` is no number in a payload.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ContractError(f"field {name!r} must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond any double
        raise ContractError(f"field {name!r} must be finite, got an integer too large") from None
    if not math.isfinite(number):
        raise ContractError(f"field {name!r} must be finite, got {value!r}")
    if not low <= number <= high:
        raise ContractError(f"field {name!r} = {number} is outside [{low}, {high}]")
    return number


def integer(value: Any, name: str, *, low: int = 0, high: int = MAX_SEQ) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ContractError(f"field {name!r} must be an integer, got {value!r}")
    if not low <= value <= high:
        raise ContractError(f"field {name!r} = {value} is outside [{low}, {high}]")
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
