"""The NMPC as a Zenoh service, through real loopback Zenoh sessions."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import zenoh
from service_support import query, subscribe

from contract import (
    Command,
    ConfigMessage,
    KeySpace,
    Plan,
    PlantState,
    SolveReply,
    SolveRequest,
    decode,
    encode,
)
from contract.mailbox import Mailbox
from controller.config import NmpcConfig
from controller.service import NmpcService

KEYS = KeySpace(vehicle_id="svc-test")
AT_START = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@pytest.fixture
def service(sessions: tuple[zenoh.Session, zenoh.Session]) -> Iterator[NmpcService]:
    with NmpcService(sessions[0], NmpcConfig(N=20, reference="time"), keys=KEYS) as svc:
        yield svc


def _subscribe(session: zenoh.Session, key: str) -> Mailbox[bytes]:
    return subscribe(session, key, depth=64)


def _query(session: zenoh.Session, key: str, payload: bytes | None) -> bytes:
    return query(session, key, payload, tries=20, timeout=10.0)


def _wait_alive(session: zenoh.Session, expected: bool) -> None:
    for _ in range(50):
        tokens = [
            r for r in session.liveliness().get(KEYS.alive("controller"), timeout=1.0) if r.ok
        ]
        if bool(tokens) == expected:
            return
        time.sleep(0.05)
    raise AssertionError(f"controller liveliness token present != {expected}")


def test_answers_each_state_with_its_command_and_plan(sessions, service) -> None:
    _, client = sessions
    commands, plans = _subscribe(client, KEYS.nmpc_cmd), _subscribe(client, KEYS.nmpc_plan)
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait_alive(client, True)
    for seq in range(3):
        publisher.put(encode(PlantState(seq=seq, t=seq * 0.1, x=AT_START)))
        command = decode(commands.get(30.0), Command)
        plan = decode(plans.get(30.0), Plan)
        assert (command.seq, plan.seq) == (seq, seq)
        assert command.mode == "track" and command.solver_status
        assert 0.0 < command.u[0] <= 0.5 + 1e-6  # speeds up from rest within the rate limit
        assert len(plan.states) == 21 and len(plan.inputs) == 20


def test_garbage_is_rejected_and_the_service_keeps_running(sessions, service) -> None:
    _, client = sessions
    commands = _subscribe(client, KEYS.nmpc_cmd)
    publisher = client.declare_publisher(KEYS.plant_state)
    _wait_alive(client, True)
    bad = (b"\x00\xff", b'{"type":"plant_state","version":9}', b"[]")
    nan_state = encode(PlantState(seq=0, t=0.0, x=AT_START)).replace(b'"gamma":0.0', b'"gamma":NaN')
    folded = encode(PlantState(seq=1, t=0.1, x=(0.0, 0.0, 0.0, 2.0, 0.0, 0.0)))  # |gamma| > pi/2
    for n, payload in enumerate((*bad, nan_state, folded), start=1):
        publisher.put(payload)
        # One at a time: of a burst, the service looks only at the newest valid state.
        deadline = time.monotonic() + 10.0
        while service.stats.rejected < n and time.monotonic() < deadline:
            time.sleep(0.01)
    publisher.put(encode(PlantState(seq=7, t=0.7, x=AT_START)))
    assert decode(commands.get(30.0), Command).seq == 7
    assert service.stats.rejected == 5
    assert service.stats.commands == 1  # none for the rejected states


def test_solve_queryable(sessions, service) -> None:
    _, client = sessions
    reply = decode(_query(client, KEYS.nmpc_solve, encode(SolveRequest(x=AT_START))), SolveReply)
    assert reply.ok and reply.command is not None and reply.plan is not None
    bad = decode(_query(client, KEYS.nmpc_solve, b"{}"), SolveReply)
    assert not bad.ok and "expected a 'solve_request'" in bad.error


def test_config_read_update_and_refusal(sessions, service) -> None:
    _, client = sessions
    current = decode(_query(client, KEYS.nmpc_config, None), ConfigMessage)
    assert current.ok and current.config["N"] == 20 and current.config["scenario"] == "paper-field"
    changed = decode(
        _query(client, KEYS.nmpc_config, encode(ConfigMessage(changes={"N": 15, "R": [20, 1, 1]}))),
        ConfigMessage,
    )
    assert changed.ok and changed.config["N"] == 15 and changed.config["R"] == [20, 1, 1]
    refused = decode(
        _query(client, KEYS.nmpc_config, encode(ConfigMessage(changes={"Q": [1, 2]}))),
        ConfigMessage,
    )
    assert not refused.ok and "needs 6 weights" in refused.error
    assert refused.config["N"] == 15  # a bad change changes nothing
    assert service.guidance.config.N == 15


def test_liveliness_token_goes_with_the_service(sessions) -> None:
    server, client = sessions
    service = NmpcService(server, NmpcConfig(N=10, reference="time"), keys=KEYS).start()
    _wait_alive(client, True)
    service.close()
    _wait_alive(client, False)


def test_plans_are_published_in_the_plant_state_order() -> None:
    """The vectorised conversion of a tractor-only plan equals the model's own mapping."""
    import numpy as np

    from controller.model import VehicleParams, controller_to_plant
    from controller.service import plant_states

    z = np.random.default_rng(1).normal(scale=0.3, size=(61, 6))
    vehicle = VehicleParams()
    expected = np.array([controller_to_plant(vehicle, "tractor", row) for row in z])
    assert np.allclose(plant_states(vehicle, "tractor", z), expected, atol=1e-12)
    assert plant_states(vehicle, "trailer", z) is z
