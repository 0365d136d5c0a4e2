"""The NMPC service under hostile, oversized and flooding input (issue 13), over real Zenoh."""

from __future__ import annotations

import logging
import os
import re
import time
from collections.abc import Callable, Iterator

import pytest
import zenoh
from service_support import query, subscribe

from contract import (
    Command,
    ConfigMessage,
    KeySpace,
    PlantState,
    SolveReply,
    SolveRequest,
    decode,
    encode,
)
from contract.mailbox import Mailbox
from controller.config import NmpcConfig
from controller.service import NmpcService

KEYS = KeySpace(vehicle_id="svc-hostile")
AT_START = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
HUGE = b"9" * 400
VAST = b"9" * 5000


@pytest.fixture
def service(sessions: tuple[zenoh.Session, zenoh.Session]) -> Iterator[NmpcService]:
    with NmpcService(sessions[0], NmpcConfig(N=20, reference="time"), keys=KEYS) as svc:
        yield svc


def _subscribe(session: zenoh.Session, key: str) -> Mailbox[bytes]:
    return subscribe(session, key, depth=256)


def _query(session: zenoh.Session, key: str, payload: bytes | None) -> bytes:
    return query(session, key, payload, tries=50, timeout=30.0)


def _alive(session: zenoh.Session) -> bool:
    return any(r.ok for r in session.liveliness().get(KEYS.alive("controller"), timeout=1.0))


def _wait(condition: Callable[[], bool], timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.02)


def _state(seq: int, x: tuple[float, ...] = AT_START) -> bytes:
    return encode(PlantState(seq=seq, t=seq * 0.1, x=x))


def _command_for(commands: Mailbox[bytes], seq: int) -> Command:
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        data = commands.get(1.0)
        if data is not None and (command := decode(data, Command)).seq == seq:
            return command
    raise AssertionError(f"no command for seq {seq}")


@pytest.mark.parametrize("digits", [HUGE, VAST, b"-" + HUGE], ids=["400", "5000", "-400"])
def test_giant_numbers_in_states_and_queries_leave_every_worker_alive(
    sessions, service, digits: bytes
) -> None:
    _, client = sessions
    commands = _subscribe(client, KEYS.nmpc_cmd)
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait(lambda: _alive(client))
    for n, field in enumerate((b'"x_t":0.0', b'"t":0.0', b'"seq":0'), start=1):
        publisher.put(_state(0).replace(field, field.split(b":")[0] + b":" + digits))
        _wait(lambda n=n: service.stats.rejected >= n)
    solve = encode(SolveRequest(x=AT_START)).replace(b'"x_t":0.0', b'"x_t":' + digits)
    error = decode(_query(client, KEYS.nmpc_solve, solve), SolveReply).error
    assert "x_t" in error or "number that cannot be read" in error
    for change in (b'{"Ts":%s}', b'{"Q":[1,1,%s,1,1,1]}', b'{"vehicle":{"L_f":%s}}'):
        payload = b'{"type":"config","version":1,"changes":' + change % digits + b"}"
        reply = decode(_query(client, KEYS.nmpc_config, payload), ConfigMessage)
        assert not reply.ok and reply.config["Ts"] == 0.1
    assert service.stats.errors == 0  # refused as bad input, not caught as a bug
    publisher.put(_state(1))
    assert _command_for(commands, 1).mode == "track"
    assert decode(_query(client, KEYS.nmpc_solve, encode(SolveRequest(x=AT_START))), SolveReply).ok
    assert _alive(client)


def test_a_handler_bug_is_logged_with_traceback_and_the_worker_goes_on(
    sessions, service, caplog: pytest.LogCaptureFixture
) -> None:
    _, client = sessions
    commands = _subscribe(client, KEYS.nmpc_cmd)
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait(lambda: _alive(client))
    real_step = service.guidance.step
    calls = {"n": 0}

    def buggy_once(*args: object, **kwargs: object) -> object:
        calls["n"] += 1
        if calls["n"] == 1:
            raise KeyError("injected handler bug")
        return real_step(*args, **kwargs)

    service.guidance.step = buggy_once  # type: ignore[method-assign]
    with caplog.at_level(logging.ERROR, logger="tractor_sil.controller"):
        publisher.put(_state(0))
        _wait(lambda: service.stats.errors == 1)
        publisher.put(_state(1))
        assert _command_for(commands, 1).mode == "track"
    bug = [r for r in caplog.records if "handler failed" in r.getMessage()]
    assert bug and bug[0].exc_info is not None and "injected handler bug" in caplog.text
    assert _alive(client)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_a_worker_that_ends_withdraws_the_token_and_flags_failure(sessions, service) -> None:
    _, client = sessions
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait(lambda: _alive(client))

    def fatal(*args: object, **kwargs: object) -> object:
        raise SystemExit("worker killed")  # not an Exception: the loop itself ends

    service.guidance.step = fatal  # type: ignore[method-assign]
    publisher.put(_state(0))
    _wait(service.failed.is_set)
    _wait(lambda: not _alive(client))


def test_a_query_bug_still_gets_a_reply(sessions, service) -> None:
    _, client = sessions

    def broken(*args: object) -> object:
        raise ZeroDivisionError("injected")

    service._solve_once = broken  # type: ignore[method-assign]
    reply = decode(_query(client, KEYS.nmpc_solve, encode(SolveRequest(x=AT_START))), SolveReply)
    assert not reply.ok and reply.error.startswith("internal error: ZeroDivisionError")
    _wait(lambda: service.stats.errors == 1)
    assert decode(_query(client, KEYS.nmpc_config, None), ConfigMessage).ok  # worker still up


def test_a_query_flood_gets_busy_replies_and_config_stays_answered(sessions, service) -> None:
    _, client = sessions
    _query(client, KEYS.nmpc_solve, encode(SolveRequest(x=AT_START)))  # discovered, warm
    request = encode(SolveRequest(x=AT_START))
    pending = [client.get(KEYS.nmpc_solve, payload=request, timeout=60.0) for _ in range(120)]
    config = decode(_query(client, KEYS.nmpc_config, None), ConfigMessage)  # during the flood
    assert config.ok
    answers = [[r for r in handler if r.ok is not None] for handler in pending]
    assert all(len(a) == 1 for a in answers), "every query gets exactly one reply"
    replies = [decode(a[0].ok.payload.to_bytes(), SolveReply) for a in answers]
    busy = [r for r in replies if not r.ok]
    assert busy and all(r.error.startswith("busy") for r in busy)
    assert any(r.ok for r in replies)
    status = decode(_query(client, KEYS.nmpc_config, None), ConfigMessage).status
    assert status["busy"] == len(busy) and status["errors"] == 0


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({"Ts": 1e-5}, "'Ts' must be in"),
        ({"N": 500}, "'N' must be at most"),
        ({"N": 150, "Ts": 0.5}, "horizon N\\*Ts"),
        ({"reference": [[0.0] * 6, [1, 0, 0, 0, 0, "1.5"]]}, "reference"),
        ({"vehicle": {"L_x": 1.0}}, "'vehicle'"),
    ],
)
def test_config_changes_that_cost_too_much_are_refused(
    sessions, service, changes: dict[str, object], reason: str
) -> None:
    _, client = sessions
    reply = decode(
        _query(client, KEYS.nmpc_config, encode(ConfigMessage(changes=changes))), ConfigMessage
    )
    assert not reply.ok
    assert pytest.approx(reply.config["Ts"]) == 0.1 and reply.config["N"] == 20
    assert re.search(reason, reply.error), reply.error


def test_unsafe_changes_are_refused_while_a_plant_runs(sessions, service) -> None:
    _, client = sessions
    commands = _subscribe(client, KEYS.nmpc_cmd)
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait(lambda: _alive(client))
    publisher.put(_state(0))
    _command_for(commands, 0)
    for change in ({"N": 15}, {"reference": [[0.0] * 6] * 2}, {"solver": "baseline"}):
        reply = decode(
            _query(client, KEYS.nmpc_config, encode(ConfigMessage(changes=change))), ConfigMessage
        )
        assert not reply.ok and "while a plant is running" in reply.error
    weights = decode(
        _query(client, KEYS.nmpc_config, encode(ConfigMessage(changes={"R": [20, 1, 1]}))),
        ConfigMessage,
    )
    assert weights.ok and weights.config["R"] == [20, 1, 1]  # a weight is safe to tune live


def test_the_log_line_names_a_reference_change(
    sessions, service, caplog: pytest.LogCaptureFixture
) -> None:
    _, client = sessions
    rows = [[0.1 * k, 0.0, 0.0, 0.0, 0.0, 0.0] for k in range(30)]
    with caplog.at_level(logging.INFO, logger="tractor_sil.controller"):
        reply = decode(
            _query(client, KEYS.nmpc_config, encode(ConfigMessage(changes={"reference": rows}))),
            ConfigMessage,
        )
    assert reply.ok
    assert "config updated: reference (30 rows)" in caplog.text


def test_a_latched_stop_is_cleared_only_by_a_new_run(sessions, service) -> None:
    _, client = sessions
    commands = _subscribe(client, KEYS.nmpc_cmd)
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait(lambda: _alive(client))
    service.guidance.stopping = True  # as after max_failures failed solves
    publisher.put(_state(5))
    assert _command_for(commands, 5).mode == "stop"
    _wait(lambda: not _alive(client))
    publisher.put(_state(6))  # the same run going on: still stopped
    assert _command_for(commands, 6).mode == "stop"
    publisher.put(_state(0))  # seq back to 0: a new run of the plant
    assert _command_for(commands, 0).mode == "track"
    assert service.stats.new_runs == 1
    _wait(lambda: _alive(client))


def test_jit_files_go_to_a_temp_dir_not_the_working_directory(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tempfile

    import casadi as ca

    from controller import fast_qp

    monkeypatch.chdir(tmp_path)
    x = ca.SX.sym("x")
    square = fast_qp._compiled(ca.Function("square", [x], [x * x]), jit=True)
    assert float(square(3.0)) == 9.0
    assert list(tmp_path.iterdir()) == []  # nothing left where the controller was started
    directory = fast_qp._jit_directory()
    assert directory.startswith(tempfile.gettempdir()) and any(
        name.endswith(".so") for name in os.listdir(directory)
    )
