"""A candump log as a regression test: record a gateway run (the gateway core fed directly with a
recorded command sequence, one corrupted frame injected), replay the log onto vcan0 with
can-utils' canplayer and with `python -m can.player`, and the ECU reacts frame by frame as in
the original run. Replay is a regression tool against a recorded ECU: the replaying ECU runs with
the recorded session token (a freshly started ECU would never engage on the log)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import can
import pytest
from socketcan_support import CHANNEL, VM_ECU_RULES, Candump, recorded_commands

from contract import Command
from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from gateway.core import CoreConfig, GatewayCore
from gateway.ecu_rules import EcuRules
from gateway.frames import EcuSession

pytestmark = pytest.mark.socketcan
CODEC = CanCodec()
COMMANDS = recorded_commands(24)
SESSION = 0x0D15EA5E  # the recorded ECU's session token
RECORDED_ECU = replace(VM_ECU_RULES, session_token=SESSION)
# counter, mode, state, exit, v_f, omega1, omega2, receive time from the first frame
Reaction = tuple[int, str, str, str, float, float, float, float]


def _react(bus: can.BusABC, frames: int, timeout: float) -> list[Reaction]:
    """The ECU's receiver rules on each ArticulatedCmd frame, at its kernel receive time (with the
    VM's receiver timeout: a stall of the emulated player is not a fault of the log)."""
    rules, out, t0 = EcuRules(RECORDED_ECU), [], None
    deadline = time.monotonic() + timeout
    while len(out) < frames and time.monotonic() < deadline:
        msg = bus.recv(timeout=0.5)
        if msg is None:
            continue
        t0 = msg.timestamp if t0 is None else t0
        t = msg.timestamp - t0
        frame = CODEC.decode(msg, SESSION)
        rules.on_frame(t, frame)  # type: ignore[arg-type]
        o = rules.update(t)
        mode = getattr(frame, "mode", "rejected")
        out.append((msg.data[1] & 15, mode, o.state, o.exit_code, o.v_f, o.omega1, o.omega2, t))
    return out


def _corrupted(msg: can.Message) -> can.Message:
    data = bytearray(msg.data)
    data[0] ^= 0xFF  # CRC no longer matches
    return can.Message(arbitration_id=msg.arbitration_id, data=bytes(data), is_extended_id=True)


@pytest.fixture(scope="module")
def original(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Reaction]]:
    from socketcan_support import require_vcan

    require_vcan()
    log = tmp_path_factory.mktemp("replay") / "original.log"
    core = GatewayCore(CoreConfig(ecu_timeout_s=5.0))  # the ECU below only listens
    core.on_frame(0.0, CODEC.encode(EcuSession(SESSION)).message)  # what the ECU announced
    tx = open_bus(BusConfig("socketcan", CHANNEL), ())
    ecu_bus = open_bus(BusConfig("socketcan", CHANNEL), (CODEC.cmd.frame_id,))
    dump = Candump(log)
    try:
        t0 = time.monotonic()
        core.set_alive(0.0, True)
        sent = 0
        for k in range(40):  # 2 s at 50 ms: commands for 1.2 s, then the stream goes stale
            now = time.monotonic() - t0
            if k < len(COMMANDS):
                core.on_command(now, Command(seq=k, t=now, u=COMMANDS[k]), lockstep=False)
            for msg in core.cycle(now).messages:
                if msg.arbitration_id == CODEC.cmd.frame_id:
                    sent += 1
                    msg = _corrupted(msg) if k == 16 else msg
                tx.send(msg)
            time.sleep(max(0.0, t0 + (k + 1) * 0.05 - time.monotonic()))
        reactions = _react(ecu_bus, sent, timeout=10)
    finally:
        frames = dump.stop()
        tx.shutdown()
        ecu_bus.shutdown()
    assert (
        len(reactions) == sent == len([m for m in frames if m.arbitration_id == CODEC.cmd.frame_id])
    )
    return log, reactions


def test_original_run_engages_faults_on_the_bad_crc_and_recovers_after_off(original):
    _, reactions = original
    states = [r[2] for r in reactions]
    assert "engaged" in states and states[-1] == "off"
    fault = states.index("fault")
    assert reactions[fault][1] == "rejected" and reactions[fault][3] == "bad_crc"


PLAYERS = {
    "canplayer": lambda log: ["canplayer", "-I", str(log)],
    "can.player": lambda log: [
        sys.executable,
        "-m",
        "can.player",
        "-i",
        "socketcan",
        "-c",
        CHANNEL,
        str(log),
    ],
}


@pytest.mark.parametrize("player", PLAYERS)
def test_replayed_log_makes_the_ecu_react_as_in_the_original_run(original, player):
    log, expected = original
    if shutil.which(PLAYERS[player](log)[0]) is None:
        pytest.skip(f"{player} not on PATH")
    ecu_bus = open_bus(BusConfig("socketcan", CHANNEL), (CODEC.cmd.frame_id,))
    try:
        replay = subprocess.Popen(PLAYERS[player](log), stderr=subprocess.PIPE, text=True)
        reactions = _react(ecu_bus, len(expected), timeout=90)
        _, err = replay.communicate(timeout=60)
    finally:
        ecu_bus.shutdown()
    assert replay.returncode == 0, err
    assert [r[:4] + r[5:7] for r in reactions] == [r[:4] + r[5:7] for r in expected]
    # While not engaged v_f ramps down at v_f_decel from the frame the ramp began on, both times
    # relative to the first frame: a replay's timing differs from the original by dt (player and
    # emulator jitter), so v_f may differ by up to v_f_decel * 2 * max|dt|, and by no more.
    pairs = list(zip(reactions, expected, strict=True))
    max_dt = max(abs(r[7] - e[7]) for r, e in pairs)
    bound = 2 * VM_ECU_RULES.v_f_decel * max_dt + 1e-3
    v_f_error = max(abs(r[4] - e[4]) for r, e in pairs)
    assert v_f_error <= bound, (v_f_error, max_dt)
