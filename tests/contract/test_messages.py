"""Round trips and every rejection path of the Zenoh message contract."""

from __future__ import annotations

import json

import pytest

from contract import (
    Command,
    ConfigMessage,
    ContractError,
    EcuStatus,
    GatewayAck,
    KeySpace,
    Plan,
    PlantState,
    SolveReply,
    SolveRequest,
    codec,
    decode,
    encode,
    encoding,
    loopback,
)

STATE = (1.0, 2.0, 0.3, 0.1, -0.05, 0.2)


@pytest.fixture(autouse=True, params=["orjson", "stdlib"])
def json_backend(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every test runs with the fast path (orjson) and with the stdlib reference path."""
    if request.param == "stdlib":
        monkeypatch.setattr(codec, "orjson", None)
    else:
        assert codec.orjson is not None, "orjson is a dependency of the project"
    return request.param


MESSAGES = [
    PlantState(seq=3, t=0.3, x=STATE, u_applied=(1.5, 0.01, -0.02)),
    Command(seq=3, t=0.3, u=(1.9, 0.1, -0.1), mode="fallback", solver_status="rti", solve_ms=1.5),
    Plan(seq=3, t=0.3, Ts=0.1, states=(STATE, STATE), inputs=((1.0, 0.0, 0.0),)),
    EcuStatus(seq=7, t=0.3, state="engaged", exit_code="none", gamma=0.1, phi=0.2, v_f=1.9),
    SolveRequest(x=STATE, u_prev=(1.0, 0.0, 0.0), step=12),
    SolveRequest(x=STATE, reference=(STATE, STATE)),
    SolveReply(ok=True, command=Command(seq=0, t=0.0, u=(0.0, 0.0, 0.0))),
    SolveReply(ok=False, error="solver failed"),
    ConfigMessage(changes={"N": 40}),
    GatewayAck(seq=3, t=0.3, counter=7, clamped=("v_f",), counts={"frames_sent": 12}),
]


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.TYPE)
def test_round_trip(message: object) -> None:
    assert decode(encode(message), type(message)) == message


def test_encoding_names_type_and_version() -> None:
    assert encoding(Command) == "application/json;tractor-sil/command/v1"


def _payload(**changes: object) -> bytes:
    obj = json.loads(encode(MESSAGES[1]))
    obj.update(changes)
    return json.dumps(obj).encode()


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", "not valid UTF-8 JSON"),
        (b"\xff\xfe", "not valid UTF-8 JSON"),
        (b"[1, 2]", "must be a JSON object"),
        (b'{"type": "command", "version": 1, "seq": 1, "t": NaN}', "non-finite"),
        (_payload(version=2), "unsupported command version 2"),
        (_payload(version=True), "unsupported"),
        (_payload(type="plan"), "expected a 'command' payload"),
        (_payload(seq=-1), "outside"),
        (_payload(seq=1.5), "must be an integer"),
        (_payload(t=True), "must be a number"),
        (_payload(u={"v_f": 1.0, "omega1": 0.0}), "missing field 'u.omega2'"),
        (_payload(u={"v_f": 1.0, "omega1": 0.0, "omega2": 0.0, "x": 1}), "unknown keys"),
        (_payload(u={"v_f": 1e308 * 10, "omega1": 0.0, "omega2": 0.0}), "non-finite"),
        (_payload(u={"v_f": 5e3, "omega1": 0.0, "omega2": 0.0}), "out of range"),
        (_payload(mode="turbo"), "not one of"),
        (_payload(solve_ms=-1.0), "outside"),
        (b" " * (1 << 21), "exceeds"),
    ],
)
def test_rejects_bad_payloads(data: bytes, reason: str) -> None:
    with pytest.raises(ContractError, match=reason):
        decode(data, Command)


def test_plan_shape_is_checked() -> None:
    bad = Plan(seq=0, t=0.0, Ts=0.1, states=(STATE,), inputs=((0.0, 0.0, 0.0),))
    with pytest.raises(ContractError, match="one more state row"):
        decode(encode(bad), Plan)


def test_encode_refuses_non_finite() -> None:
    with pytest.raises(ContractError, match="cannot encode"):
        encode(Command(seq=0, t=0.0, u=(float("nan"), 0.0, 0.0)))


def test_key_space() -> None:
    keys = KeySpace(prefix="farm/tractor", vehicle_id="t-01")
    assert keys.nmpc_cmd == "farm/tractor/t-01/nmpc/cmd"
    assert keys.alive("controller") == "farm/tractor/t-01/alive/controller"
    with pytest.raises(ContractError, match="not allowed"):
        KeySpace(vehicle_id="*")
    with pytest.raises(ContractError, match="unknown component"):
        keys.alive("router")


def test_loopback_config_never_multicasts() -> None:
    config = json.loads(loopback(7447, [7448]))
    assert config["mode"] == "peer"
    assert config["scouting"]["multicast"]["enabled"] is False
    assert config["listen"]["endpoints"] == ["tcp/127.0.0.1:7447"]
    assert config["connect"]["endpoints"] == ["tcp/127.0.0.1:7448"]
    with pytest.raises(ContractError, match="port"):
        loopback(70000)


def test_the_reference_clock_is_optional_and_never_ahead_of_seq() -> None:
    """plant_state's clock: steps since the vehicle first moved (the reference step); absent = seq."""
    state = PlantState(seq=30, t=3.0, x=STATE, clock=12)
    assert decode(encode(state), PlantState).clock == 12
    assert decode(encode(PlantState(seq=30, t=3.0, x=STATE)), PlantState).clock is None
    base = json.loads(encode(state))
    for bad, reason in ((31, "outside"), (-1, "outside"), (True, "integer"), (1.5, "integer")):
        with pytest.raises(ContractError, match=reason):
            decode(json.dumps({**base, "clock": bad}).encode(), PlantState)
