"""Hostile numbers in every numeric field: each is a ContractError with its reason, never a raw
OverflowError/ValueError/TypeError that would kill a worker thread (issues 12 and 13)."""

from __future__ import annotations

import copy
import json
from typing import Any

import pytest

from contract import (
    Command,
    ConfigMessage,
    ContractError,
    EcuStatus,
    GatewayAck,
    Plan,
    PlantState,
    SolveRequest,
    codec,
    decode,
    encode,
)
from contract.fields import MAX_SEQ, finite, integer, plain_json

STATE = (1.0, 2.0, 0.3, 0.1, -0.05, 0.2)
HUGE = "9" * 400  # too big for a double: float() raises OverflowError
VAST = "9" * 5000  # beyond Python's 4300-digit int limit: int() raises ValueError while parsing


@pytest.fixture(autouse=True, params=["orjson", "stdlib"])
def json_backend(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    if request.param == "stdlib":
        monkeypatch.setattr(codec, "orjson", None)
    return request.param


def _payload(message: Any) -> dict[str, Any]:
    return json.loads(encode(message))


def _with(payload: dict[str, Any], path: tuple[Any, ...], raw: str) -> bytes:
    """The payload as JSON text with the value at `path` replaced by the raw JSON text `raw`."""
    marker = "__MARK__"
    changed = copy.deepcopy(payload)
    node = changed
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = marker
    return json.dumps(changed).replace(f'"{marker}"', raw).encode()


# (message, path of a numeric field) for every kind of number the contract reads.
NUMERIC_FIELDS = [
    (PlantState(seq=3, t=0.3, x=STATE), ("state", "x_t")),
    (PlantState(seq=3, t=0.3, x=STATE), ("t",)),
    (PlantState(seq=3, t=0.3, x=STATE), ("seq",)),
    (PlantState(seq=3, t=0.3, x=STATE), ("u_applied", "v_f")),
    (Command(seq=3, t=0.3, u=(1.0, 0.0, 0.0)), ("u", "omega1")),
    (Command(seq=3, t=0.3, u=(1.0, 0.0, 0.0)), ("solve_ms",)),
    (Command(seq=3, t=0.3, u=(1.0, 0.0, 0.0)), ("failures",)),
    (Plan(seq=1, t=0.1, Ts=0.1, states=(STATE, STATE), inputs=((1.0, 0.0, 0.0),)), ("Ts",)),
    (
        Plan(seq=1, t=0.1, Ts=0.1, states=(STATE, STATE), inputs=((1.0, 0.0, 0.0),)),
        ("states", 1, 2),
    ),
    (
        EcuStatus(seq=1, t=0.1, state="off", exit_code="none", gamma=0.0, phi=0.0, v_f=0.0),
        ("gamma",),
    ),
    (SolveRequest(x=STATE, step=4), ("state", "x_t")),
    (SolveRequest(x=STATE, step=4), ("step",)),
    (SolveRequest(x=STATE, reference=(STATE, STATE)), ("reference", 0, 0)),
    (GatewayAck(seq=1, t=0.1, counter=2, counts={"frames_sent": 3}), ("counts", "frames_sent")),
]
IDS = [f"{m.TYPE}-{'.'.join(map(str, p))}" for m, p in NUMERIC_FIELDS]


@pytest.mark.parametrize(("message", "path"), NUMERIC_FIELDS, ids=IDS)
@pytest.mark.parametrize(
    ("raw", "reason"),
    [
        (HUGE, "too large|outside|cannot be read"),
        ("-" + HUGE, "too large|outside|cannot be read"),
        (VAST, "cannot be read|too large|outside"),
        ("1e999", "finite|not valid|outside|cannot be read|must be an integer"),
        ("NaN", "non-finite|not valid"),
        ("-Infinity", "non-finite|not valid"),
        ('"1.5"', "must be a number|must be an integer"),
        ("true", "must be a number|must be an integer"),
        ("null", "must be a number|must be an integer|must be an object"),
        ("[1.5]", "must be a number|must be an integer"),
    ],
    ids=[
        "400-digits",
        "neg-400-digits",
        "5000-digits",
        "1e999",
        "nan",
        "-inf",
        "text",
        "true",
        "null",
        "list",
    ],
)
def test_hostile_number_is_a_contract_error_with_its_reason(
    message: Any, path: tuple[Any, ...], raw: str, reason: str
) -> None:
    if path == ("step",) and raw == "null":
        assert decode(_with(_payload(message), path, raw), SolveRequest).step is None  # documented
        return
    data = _with(_payload(message), path, raw)
    with pytest.raises(ContractError, match=reason):
        decode(data, type(message))


@pytest.mark.parametrize("path", [("Ts",), ("Q", 2), ("vehicle", "L_f"), ("reference", 1, 0)])
@pytest.mark.parametrize("raw", [HUGE, VAST, "-" + HUGE, "1e999"])
def test_config_changes_refuse_numbers_no_reader_can_hold(path: tuple[Any, ...], raw: str) -> None:
    changes: dict[str, Any] = {
        "Ts": 0.1,
        "Q": [1.0] * 6,
        "vehicle": {"L_f": 1.0},
        "reference": [[0.0] * 6, [1.0] * 6],
    }
    payload = _payload(ConfigMessage(changes=changes))
    with pytest.raises(ContractError, match=r"too large|finite|cannot be read|not valid"):
        decode(_with(payload, ("changes", *path), raw), ConfigMessage)


def test_config_changes_with_ordinary_values_pass_unchanged() -> None:
    changes = {"N": 40, "Q": [1, 2.5, 0, 3, 4, 5], "solver": "fast", "vehicle": {"L_f": 1.2}}
    assert decode(encode(ConfigMessage(changes=changes)), ConfigMessage).changes == changes


def test_seq_limit_is_exact_in_a_double() -> None:
    base = _payload(PlantState(seq=0, t=0.0, x=STATE))
    assert decode(_with(base, ("seq",), str(MAX_SEQ)), PlantState).seq == 2**53 - 1
    with pytest.raises(ContractError, match="outside"):
        decode(_with(base, ("seq",), str(2**53)), PlantState)
    step = _payload(SolveRequest(x=STATE, step=1))
    with pytest.raises(ContractError, match="outside"):
        decode(_with(step, ("step",), str(2**53)), SolveRequest)


@pytest.mark.parametrize(
    "message",
    [
        PlantState(seq=3, t=0.3, x=STATE),
        Command(seq=3, t=0.3, u=(1.0, 0.0, 0.0)),
        SolveRequest(x=STATE),
        ConfigMessage(changes={"N": 40}),
        GatewayAck(seq=1, t=0.1, counter=2),
    ],
    ids=lambda m: m.TYPE,
)
def test_unknown_top_level_field_is_rejected(message: Any) -> None:
    payload = _payload(message)
    payload["sneaky"] = 1
    with pytest.raises(ContractError, match=r"unknown field\(s\) \['sneaky'\]"):
        decode(json.dumps(payload).encode(), type(message))


def test_field_readers_name_the_kind_not_the_value() -> None:
    # A refused giant must not be printed in full (str() of it may itself fail).
    with pytest.raises(ContractError, match=r"too large for a number \(401 digits\)") as err:
        finite(10**400, "x")
    with pytest.raises(ContractError, match=r"\(400 digits\)"):
        finite(10**400 - 1, "x")
    assert len(str(err.value)) < 120
    with pytest.raises(ContractError, match="outside") as err:
        integer(10**5000, "seq")
    assert len(str(err.value)) < 120
    with pytest.raises(ContractError, match="must be a number, got null"):
        finite(None, "x")
    with pytest.raises(ContractError, match="must be a number, got true"):
        finite(True, "x")
    with pytest.raises(ContractError, match=r"must be a number, got text '1\.5'"):
        finite("1.5", "x")


def test_plain_json_walks_deep_values_without_recursion() -> None:
    deep: Any = 1
    for _ in range(50_000):
        deep = [deep]
    assert plain_json(deep, "deep") is deep
    deep_bad: Any = 10**400
    for _ in range(50_000):
        deep_bad = {"a": deep_bad}
    with pytest.raises(ContractError, match="too large"):
        plain_json(deep_bad, "deep")
