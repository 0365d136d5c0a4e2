"""Per-role access control on real Zenoh sessions: a session holding the plant's credentials
(a leaked password) reaches an authenticated component but cannot pose as another role: its
nmpc/cmd, its alive/controller token and its nmpc/config queryable go nowhere, while its own
plant/state arrives (the link works: the check bites). The controller's own credentials do get
nmpc/cmd through."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh
from polling import wait_for

from contract import KeySpace, loopback
from contract.zenoh_config import with_auth
from contract.zenoh_session import open_session
from sil.commands.common import zenoh_config_text
from sil.credentials import RunCredentials, password_from

KEYS = KeySpace(vehicle_id="roles")
SIL_DICTIONARY = Path(__file__).resolve().parents[2] / "config" / "zenoh" / "credentials.txt"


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
        assert wait_for(lambda: len(list(leaked.info.peers_zid())) == 1)
        time.sleep(0.3)  # the gateway's subscriptions reach the new peer
        queryable = leaked.declare_queryable(KEYS.nmpc_config, lambda q: q.reply(q.key_expr, b"x"))
        token = leaked.liveliness().declare_token(KEYS.alive("controller"))
        leaked.put(KEYS.nmpc_cmd, b"forged")
        leaked.put(KEYS.plant_state, b"own key")
        assert wait_for(lambda: ("state", b"own key") in got)  # the link carries its own role
        replies = list(gateway.get(KEYS.nmpc_config, timeout=1.0))
        assert [r for r in replies if r.ok is not None] == []
        assert ("cmd", b"forged") not in got and alive == []
        probe = list(gateway.liveliness().get(KEYS.alive("controller"), timeout=1.0))
        assert [r for r in probe if r.ok is not None] == []

        controller = open_session(credentials.secure(loopback(None, [port]), "controller"))
        assert wait_for(lambda: len(list(controller.info.peers_zid())) == 1)
        time.sleep(0.3)
        controller_token = controller.liveliness().declare_token(KEYS.alive("controller"))
        controller.put(KEYS.nmpc_cmd, b"real")
        assert wait_for(lambda: ("cmd", b"real") in got and alive == [True])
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


def test_other_dictionary_users_are_readers_through_the_cli_options(
    free_port: Callable[[], int],
) -> None:
    """`--auth-file` with the SIL dictionary (users plant, controller, gateway, observer): the
    observer sees the gateway's ecu/status but its command and token go nowhere."""
    port = free_port()
    args = argparse.Namespace(
        zenoh_config=None, router=None, listen=port, connect=[], auth_file=SIL_DICTIONARY,
        zenoh_user="gateway", prefix=KEYS.prefix, vehicle_id=KEYS.vehicle_id,
    )  # fmt: skip
    gateway = open_session(zenoh_config_text(args))
    got: list[bytes] = []
    alive: list[bool] = []
    sub = gateway.declare_subscriber(KEYS.nmpc_cmd, lambda s: got.append(_bytes(s)))
    live = gateway.liveliness().declare_subscriber(
        KEYS.alive("controller"), lambda s: alive.append(True)
    )
    observer_config = with_auth(loopback(None, [port]), "observer", _password("observer"))
    observer = open_session(observer_config)
    try:
        seen: list[bytes] = []
        status = observer.declare_subscriber(KEYS.ecu_status, lambda s: seen.append(_bytes(s)))
        assert wait_for(lambda: len(list(observer.info.peers_zid())) == 1)
        time.sleep(0.3)
        token = observer.liveliness().declare_token(KEYS.alive("controller"))
        observer.put(KEYS.nmpc_cmd, b"forged")

        def status_seen() -> bool:  # the link works: the observer reads what the gateway puts
            gateway.put(KEYS.ecu_status, b"status")
            return bool(seen)

        assert wait_for(status_seen)
        time.sleep(0.3)
        assert got == [] and alive == []
        del status, token
    finally:
        sub.undeclare()
        live.undeclare()
        observer.close()
        gateway.close()


def _password(user: str) -> str:
    return password_from(SIL_DICTIONARY, user)
