"""Only leak-proof Zenoh configurations open a session."""

from __future__ import annotations

import json
import time

import pytest

from contract import ContractError, loopback
from contract.zenoh_session import config_from, open_session


def _with(**overrides: object) -> str:
    config = json.loads(loopback(None))
    config.update(overrides)
    return json.dumps(config)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        (
            '{"scouting": {"multicast": {"enabled": false}}, "listen": {"endpoints": []}}',
            "set mode",
        ),
        (_with(scouting={"multicast": {"enabled": True}}), "multicast"),
        ('{"mode": "peer", "scouting": {"multicast": {"enabled": false}}}', "explicit listen"),
        (_with(listen={"endpoints": ["tcp/0.0.0.0:7447"]}), "not on loopback"),
        (_with(connect={"endpoints": ["tcp/192.168.1.5:7447"]}), "not on loopback"),
        ("{mode: ", "invalid zenoh config"),
    ],
)
def test_unsafe_configs_are_refused(text: str, reason: str) -> None:
    with pytest.raises(ContractError, match=reason):
        config_from(text)


def test_remote_endpoints_need_explicit_consent() -> None:
    config = config_from(_with(connect={"endpoints": ["tcp/192.168.1.5:7447"]}), allow_remote=True)
    assert json.loads(config.get_json("connect/endpoints")) == ["tcp/192.168.1.5:7447"]


def test_missing_file(tmp_path) -> None:
    with pytest.raises(ContractError, match="does not exist"):
        config_from(tmp_path / "nope.json5")


def test_loopback_session_opens_and_closes(tmp_path) -> None:
    path = tmp_path / "z.json5"
    path.write_text(loopback(None))
    session = open_session(path)
    try:  # the session works: it hears its own put
        received = []
        session.declare_subscriber("test/echo", lambda s: received.append(s.payload.to_bytes()))
        deadline = time.monotonic() + 10.0
        while not received and time.monotonic() < deadline:
            session.put("test/echo", b"hello")
            time.sleep(0.05)
        assert received and received[0] == b"hello"
    finally:
        session.close()
    assert session.is_closed()
