"""Near-valid payloads for the fuzz tests: a valid message's JSON object with ONE field perturbed.

Random bytes almost never parse as a payload of the right type, so they never reach the field
checks; these do. `near_valid(obj)` draws one leaf (or one object) of `obj` and perturbs it: a
hostile value ("1.5", true, null, a huge integer, ±inf spelt 1e999, a list, an object), a small
numeric change that keeps it valid, a deleted key or an unknown key added. It returns the perturbed
JSON text and the name the contract must blame (the nearest object key on the path to the leaf).
"""

from __future__ import annotations

import copy
import json
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

Path = tuple[str | int, ...]
HOSTILE: tuple[Any, ...] = ("1.5", True, False, None, [], {}, 10**400, -(10**30), -1, 1e308)
OVERFLOW = "__overflow__"  # written as 1e999: JSON has no inf, but the literal overflows to it


@dataclass(frozen=True)
class Perturbation:
    text: str  # the payload
    path: Path  # where the change is
    kind: str  # "hostile", "nudge", "delete" or "extra"
    value: Any  # what was put there (None for delete)

    @property
    def blamed(self) -> tuple[str, ...]:
        """The names a refusal may blame: the object keys on the path to the change (a range
        check names the whole vector, a type check the entry; an unknown key blames its object)."""
        path = self.path[:-1] if self.kind == "extra" else self.path
        return tuple(p for p in path if isinstance(p, str)) or ("",)

    def named_in(self, message: str) -> bool:
        return any(name in message for name in self.blamed)


def leaves(obj: Any, path: Path = ()) -> list[Path]:
    """Every path to a scalar, list or object inside obj (excluding the root)."""
    out: list[Path] = [path] if path else []
    if isinstance(obj, dict):
        for key, value in obj.items():
            out += leaves(value, (*path, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            out += leaves(value, (*path, i))
    return out


def _parent(obj: Any, path: Path) -> Any:
    for p in path[:-1]:
        obj = obj[p]
    return obj


def _dump(obj: Any) -> str:
    text = json.dumps(obj)
    return text.replace(f'"{OVERFLOW}"', "1e999")


@st.composite
def near_valid(draw: st.DrawFn, valid: dict[str, Any]) -> Perturbation:
    obj = copy.deepcopy(valid)
    path = draw(st.sampled_from(leaves(obj)))
    parent, key = _parent(obj, path), path[-1]
    current = parent[key]
    kinds = ["hostile", "hostile", "hostile"]
    if isinstance(current, int | float) and not isinstance(current, bool):
        kinds += ["nudge", "nudge"]
    if isinstance(parent, dict):
        kinds.append("delete")
    if isinstance(current, dict):
        kinds.append("extra")
    kind = draw(st.sampled_from(kinds))
    value: Any = None
    if kind == "hostile":
        value = draw(st.sampled_from((*HOSTILE, OVERFLOW, "")))
        parent[key] = value
    elif kind == "nudge":
        value = current * draw(st.sampled_from((0.5, 0.999, 1.001, 2.0))) if current else 0.25
        value = type(current)(value) if isinstance(current, int) else value
        parent[key] = value
    elif kind == "delete":
        del parent[key]
    else:
        value = draw(st.sampled_from(("zz", "X_T", "__proto__")))
        current[value] = 0.0
        path = (*path, value)
    return Perturbation(_dump(obj), path, kind, value)


def counted(
    strategy: st.SearchStrategy[Any],
    check: Callable[[Any, Counter[str]], None],
    max_examples: int,
) -> Counter[str]:
    """Run `check(example, outcomes)` on `max_examples` examples of `strategy` and return the
    outcomes it counted. Derandomized and without an example database: the counts are the same
    on every run, so a fuzz test can assert that each branch it names was reached."""
    outcomes: Counter[str] = Counter()

    @settings(max_examples=max_examples, deadline=None, database=None, derandomize=True)
    @given(strategy)
    def one(example: Any) -> None:
        check(example, outcomes)

    one()
    return outcomes
