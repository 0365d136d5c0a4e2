"""Access control, for real: a Gateway whose Zenoh session enforces config/zenoh/access_control.json5
(user/password authenticated peers on loopback), the controller and a rogue session (valid
credentials, user "observer") publishing commands, and a CAN monitor on the gateway's bus. The
rogue's commands carry v_f = 1.7 m/s, the controller's 0.5 m/s: any engaged ArticulatedCmd with
1.7 means a rogue command reached the bus. A control run without the ACL shows the check bites."""

from __future__ import annotations

import json
import re
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import can
import zenoh

from contract import Command, encode, encoding
from contract.zenoh_session import open_session
from gateway.bridge import Gateway, GatewayConfig
from gateway.bus import BusConfig
from sil.faults.common import Row
from sil.faults.taps import CanMonitor
from sil.ports import free_loopback_ports
from sil.virtual_ecu import VirtualEcu

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config" / "zenoh"
ACL_FILE = CONFIG_DIR / "access_control.json5"
CREDENTIALS = CONFIG_DIR / "credentials.txt"
CONTROLLER_V, ROGUE_V = 0.5, 1.7
ECU_CYCLE_S = 0.05  # the ECU's ArticulatedState/EcuSession cycle (the gateway times it out)


def password(user: str) -> str:
    for line in CREDENTIALS.read_text().splitlines():
        name, _, secret = line.partition(":")
        if name == user:
            return secret
    raise KeyError(user)


def access_control() -> dict:
    text = "\n".join(re.sub(r"^\s*//.*$", "", line) for line in ACL_FILE.read_text().splitlines())
    return json.loads(text)["access_control"]


def session_config(
    user: str, secret: str, listen: int | None, connect: list[int], acl: bool
) -> str:
    config: dict = {
        "mode": "peer",
        "listen": {"endpoints": [f"tcp/127.0.0.1:{listen}"] if listen else []},
        "connect": {"endpoints": [f"tcp/127.0.0.1:{p}" for p in connect]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {
            "auth": {
                "usrpwd": {"user": user, "password": secret, "dictionary_file": str(CREDENTIALS)}
            }
        },
    }
    if acl:
        config["access_control"] = access_control()
    return json.dumps(config)


def _publish(session: zenoh.Session, key: str, seq: int, v_f: float) -> None:
    command = Command(seq=seq, t=0.0, u=(v_f, 0.0, 0.0), mode="track")
    session.put(key, encode(command), encoding=zenoh.Encoding(encoding(Command)))


def exchange(with_acl: bool, rogue_secret: str | None = None) -> dict:
    """Controller and rogue publish; then the controller leaves and the rogue takes over its
    liveliness key. Returns the engaged v_f values seen on the bus in each phase."""
    port = free_loopback_ports(1)[0]
    bus = BusConfig("virtual", f"acl-{uuid.uuid4().hex[:8]}")
    gateway_zenoh = session_config("gateway", password("gateway"), port, [], with_acl)
    gateway = Gateway(GatewayConfig(zenoh_config=gateway_zenoh, bus=bus, clock="realtime"))
    monitor = CanMonitor(bus)
    stack = ExitStack()
    stack.enter_context(_announcing_ecu(bus))
    gateway.start()
    user_cfg = session_config("controller", password("controller"), None, [port], False)
    rogue_cfg = session_config(
        "observer", rogue_secret or password("observer"), None, [port], False
    )
    controller, rogue = open_session(user_cfg), open_session(rogue_cfg)
    keys = gateway.config.keys
    try:
        token = controller.liveliness().declare_token(keys.alive("controller"))
        time.sleep(0.5)
        for seq in range(1, 21):
            _publish(controller, keys.nmpc_cmd, seq, CONTROLLER_V)
            _publish(rogue, keys.nmpc_cmd, 10_000 + seq, ROGUE_V)
            time.sleep(0.05)
        both = _engaged_speeds(monitor, 0.0)
        token.undeclare()
        controller.close()
        time.sleep(0.3)
        takeover = time.monotonic()
        rogue_token = rogue.liveliness().declare_token(keys.alive("controller"))
        time.sleep(0.3)
        for seq in range(20_001, 20_021):
            _publish(rogue, keys.nmpc_cmd, seq, ROGUE_V)
            time.sleep(0.05)
        alone = _engaged_speeds(monitor, takeover)
        rogue_token.undeclare()
        counts = gateway.stats()
    finally:
        rogue.close()
        gateway.stop()
        stack.close()
        monitor.close()
    return {
        "both": both,
        "rogue_alone": alone,
        "gateway_commands_received": counts["commands_received"],
    }


@contextmanager
def _announcing_ecu(bus: BusConfig) -> Iterator[VirtualEcu]:
    """A tractor ECU on the bus that announces its session and state every cycle, as a real one
    does: without it the gateway (issue 11's session binding) never sends an engaged frame."""
    ecu_bus = can.Bus(interface=bus.interface, channel=bus.channel, receive_own_messages=False)
    ecu = VirtualEcu(ecu_bus)
    stop = threading.Event()

    def announce() -> None:
        while not stop.wait(ECU_CYCLE_S):
            ecu.send_state(time.monotonic(), 0.0, 0.0, 0.0)

    ecu.send_state(time.monotonic(), 0.0, 0.0, 0.0)
    thread = threading.Thread(target=announce, name="acl-ecu", daemon=True)
    thread.start()
    try:
        yield ecu
    finally:
        stop.set()
        thread.join()
        ecu_bus.shutdown()


def _engaged_speeds(monitor: CanMonitor, since: float) -> list[float]:
    return [round(f.v_f, 3) for _, f in monitor.commands(since) if f.mode == "engaged"]


def access_control_row(out: Path | None = None) -> Row:
    row = Row(
        "another session publishes commands (zenoh access control, usrpwd peers)",
        "denied: its commands and its liveliness token never reach the gateway; none on CAN",
    )
    enforced = exchange(with_acl=True)
    control = exchange(with_acl=False)
    rogue_on_bus = sum(v == ROGUE_V for v in enforced["both"] + enforced["rogue_alone"])
    row.observed = {
        "acl_controller_frames": sum(v == CONTROLLER_V for v in enforced["both"]),
        "acl_rogue_frames": rogue_on_bus,
        "acl_engaged_after_takeover": len(enforced["rogue_alone"]),
        "acl_gateway_commands_received": enforced["gateway_commands_received"],
        "control_without_acl_rogue_frames": sum(
            v == ROGUE_V for v in control["both"] + control["rogue_alone"]
        ),
    }
    row.passed = (
        row.observed["acl_controller_frames"] > 0
        and rogue_on_bus == 0
        and row.observed["acl_engaged_after_takeover"] == 0
        and row.observed["control_without_acl_rogue_frames"] > 0
    )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "row.json").write_text(json.dumps(row.as_dict(), indent=2) + "\n")
    return row
