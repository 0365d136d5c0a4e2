"""Per-role access control on real Zenoh sessions: a session holding the plant's credentials
(a leaked password) reaches an authenticated component but cannot pose as another role: its
nmpc/cmd, its alive/controller token and its nmpc/config queryable go nowhere, while its own
plant/state arrives (the link works: the check bites). The controller's own credentials do get
nmpc/cmd through."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest
import zenoh

from contract import KeySpace, loopback
from contract.zenoh_session import open_session
from sil.credentials import RunCredentials

KEYS = KeySpace(vehicle_id="roles")


def _wait_for(predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return False


@pytest.fixture
def credentials() -> Iterator[RunCredentials]:
    made = RunCredentials.create(KEYS)
    yield made
    made.remove()


def test_leaked_plant_password_cannot_pose_as_controller(
    credentials: RunCredentials, free_port: Callable[[], int]
) -> None:
    port = free_port()
    gateway = open_session(credentials.secure(loopback(port), "gateway"))
    got: list[tuple[str, bytes]] = []
    alive: list[bool] = []
    subs = [
        gateway.declare_subscriber(KEYS.nmpc_cmd, lambda s: got.append(("cmd", _bytes(s)))),
        gateway.declare_subscriber(KEYS.plant_state, lambda s: got.append(("state", _bytes(s)))),
        gateway.liveliness().declare_subscriber(
            KEYS.alive("controller"), lambda s: alive.append(s.kind == zenoh.SampleKind.PUT)
        ),
    ]
    leaked = open_session(credentials.secure(loopback(None, [port]), "plant"))
    controller = None
    try:
        assert _wait_for(lambda: len(list(leaked.info.peers_zid())) == 1)
        time.sleep(0.3)  # the gateway's subscriptions reach the new peer
        queryable = leaked.declare_queryable(KEYS.nmpc_config, lambda q: q.reply(q.key_expr, b"x"))
        token = leaked.liveliness().declare_token(KEYS.alive("controller"))
        leaked.put(KEYS.nmpc_cmd, b"forged")
        leaked.put(KEYS.plant_state, b"own key")
        assert _wait_for(lambda: ("state", b"own key") in got)  # the link carries its own role
        replies = list(gateway.get(KEYS.nmpc_config, timeout=1.0))
        assert [r for r in replies if r.ok is not None] == []
        assert ("cmd", b"forged") not in got and alive == []
        probe = list(gateway.liveliness().get(KEYS.alive("controller"), timeout=1.0))
        assert [r for r in probe if r.ok is not None] == []

        controller = open_session(credentials.secure(loopback(None, [port]), "controller"))
        assert _wait_for(lambda: len(list(controller.info.peers_zid())) == 1)
        time.sleep(0.3)
        controller_token = controller.liveliness().declare_token(KEYS.alive("controller"))
        controller.put(KEYS.nmpc_cmd, b"real")
        assert _wait_for(lambda: ("cmd", b"real") in got and alive == [True])
        assert ("cmd", b"forged") not in got
        del queryable, token, controller_token
    finally:
        for sub in subs:
            sub.undeclare()
        leaked.close()
        if controller is not None:
            controller.close()
        gateway.close()


def _bytes(sample: zenoh.Sample) -> bytes:
    return bytes(sample.payload.to_bytes())
