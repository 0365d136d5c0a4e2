"""Fault rows on the components (processes layout: controller and gateway are child processes on
a loopback tcphub CAN bus): the controller SIGKILLed mid-turn, then restarted; the gateway
SIGKILLed, then restarted.

Time: lockstep. The plant waits for each command up to `deadline_s` of wall time and then steps
anyway, so sim time goes on (one step per deadline) while a component is dead, and the ECU's
200 ms timeout runs in sim time. The gateway's reaction to a lost controller is event-driven (the
liveliness token vanishes when the process dies), so its latency is measured in wall time on the
bus by a CAN monitor, from the SIGKILL to the first "off" frame."""

from __future__ import annotations

import time
from pathlib import Path

import zenoh

from contract import Command, ConfigMessage, PlantState, decode, encode, loopback
from contract.zenoh_config import with_auth
from contract.zenoh_session import open_session
from sil.faults.common import (
    TS,
    V_F_DECEL,
    Hooks,
    Row,
    alive,
    disengages,
    max_decel_per_step,
    rounded,
    run,
    stopped_at,
    wait_until,
)
from sil.faults.taps import CanMonitor
from sil.plant_node import StepRecord
from sil.runner import RunContext

MID_TURN_STEP = 260  # row 1 ends at ~208 steps; the first headland turn runs to ~330
OFF_LATENCY_S = 0.2 + 0.05  # 200 ms + one 50 ms command cycle
DEADLINE_S = 0.3
START_TIMEOUT_S = 300.0  # a restarted child compiles its solver; slow on a loaded machine


class KillHooks(Hooks):
    """SIGKILL `component` after step `kill_step`; optionally start it again once the vehicle
    stands still, and block the loop (sim time frozen) until it is up."""

    def __init__(self, component: str, kill_step: int, restart: bool) -> None:
        super().__init__()
        self.component, self.kill_step, self.restart = component, kill_step, restart
        self.monitor: CanMonitor | None = None
        self.kill_wall = self.restart_wall = 0.0
        self.kill_t = self.restart_t = None

    def on_start(self, context: RunContext) -> None:
        super().on_start(context)
        self.monitor = CanMonitor(context.components.spec.bus)

    def step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        components = context.components
        if k == self.kill_step:
            self.kill_wall, self.kill_t = time.monotonic(), record.t + TS
            getattr(components, f"stop_{self.component}")(kill=True)
        elif (
            self.restart
            and self.kill_t is not None
            and self.restart_t is None
            and not record.applied.engaged
            and abs(record.applied.v_f) < 1e-9
        ):
            self.restart_wall, self.restart_t = time.monotonic(), record.t + TS
            getattr(components, f"start_{self.component}")()
            if not wait_until(lambda: alive(context, self.component), START_TIMEOUT_S):
                raise RuntimeError(f"{self.component} did not come back")
        return True

    def close(self) -> None:
        if self.monitor is not None:
            self.monitor.close()


def _motion(hooks: KillHooks) -> dict:
    records, kill_t = hooks.records, hooks.kill_t or 0.0
    before = [r for r in records if r.t < kill_t]
    v0 = abs(before[-1].applied.v_f) if before else 0.0
    off = next((r for r in records if r.t >= kill_t and not r.applied.engaged), None)
    stop_t = stopped_at(records, kill_t)
    return {
        "v_f_at_kill": round(v0, 3),
        "ecu_disengaged_after_s": rounded(off.t - kill_t) if off else None,
        "ecu_exit_code": off.applied.exit_code if off else None,
        "stop_after_s": rounded(stop_t - kill_t) if stop_t is not None else None,
        "stop_bound_s": round(v0 / V_F_DECEL + 2 * TS, 3),
        "max_decel_per_step": round(max_decel_per_step(records, kill_t), 4),
    }


def controller_killed(out: Path, kill_step: int = MID_TURN_STEP, restart: bool = False) -> Row:
    hooks = KillHooks("controller", kill_step, restart)
    try:
        result = run(out, hooks, layout="processes", deadline_s=DEADLINE_S, steps=kill_step + 80)
    finally:
        hooks.close()
    assert hooks.monitor is not None
    offs = [
        (w, f)
        for w, f in hooks.monitor.commands(hooks.kill_wall)
        if f.mode == "off" and f.stop_reason == "controller_lost"
    ]
    motion = _motion(hooks)
    off_after = offs[0][0] - hooks.kill_wall if offs else None
    if not restart:
        row = Row(
            "controller process killed mid-turn (SIGKILL)",
            f"gateway 'off' frames within {OFF_LATENCY_S * 1e3:.0f} ms; ECU disengages; v_f to 0 "
            "within the rate limit; run exit remote_command_timeout",
        )
        row.observed = {
            "kill_step": kill_step,
            "off_frame_after_ms": rounded(off_after * 1e3 if off_after is not None else None, 1),
            **motion,
            "run_exit": result.exit_reason,
        }
        row.passed = (
            off_after is not None
            and off_after <= OFF_LATENCY_S
            and motion["ecu_exit_code"] == "remote_command_timeout"
            and motion["stop_after_s"] is not None
            and motion["stop_after_s"] <= motion["stop_bound_s"] + 1e-9
            and motion["max_decel_per_step"] <= V_F_DECEL * TS + 1e-6
            and result.exit_reason == "remote_command_timeout"
        )
        return row
    return _restart_row(hooks, result.exit_reason, result.metrics, "controller")


def _restart_row(hooks: KillHooks, exit_reason: str, metrics: dict, component: str) -> Row:
    assert hooks.monitor is not None
    records = hooks.records
    restart_t = hooks.restart_t
    stop_t = stopped_at(records, hooks.kill_t or 0.0)
    down = [r for r in records if stop_t is not None and stop_t <= r.t < (restart_t or 1e9)]
    motion_while_down = max((abs(r.applied.v_f) for r in down), default=None)
    reengaged = next(
        (r for r in records if restart_t and r.t >= restart_t and r.applied.engaged), None
    )
    modes = [f.mode for _, f in hooks.monitor.commands(hooks.restart_wall)]
    sequence_ok = _fresh_sequence(modes)
    after = [r for r in records if reengaged and r.t >= reengaged.t]
    offs = disengages(records)
    row = Row(
        f"{component} restarted after a SIGKILL",
        "ECU safe while it is down; no motion until a fresh off->armed->engaged sequence; "
        "then tracking resumes",
    )
    row.observed = {
        **_motion(hooks),
        "v_f_max_while_down": rounded(motion_while_down),
        "steps_down": len(down),
        "reengaged_after_restart_s": rounded(reengaged.t - restart_t)
        if reengaged and restart_t
        else None,
        "fresh_sequence_seen": sequence_ok,
        "engaged_steps_after": sum(r.applied.engaged for r in after),
        "steps_after": len(after),
        "disengages": len(offs),
        "cross_track_straight_max_m": rounded(
            metrics["tracking"]["path"]["cross_track_straight_max"], 4
        ),
        "run_exit": exit_reason,
    }
    row.passed = (
        motion_while_down is not None
        and motion_while_down < 1e-6  # floats: the ramp ends at ~1e-15 m/s, not exactly 0
        and reengaged is not None
        and sequence_ok
        and len(after) > 10
        and all(r.applied.engaged for r in after)
        and any(abs(r.applied.v_f) > 0.5 for r in after)
        and exit_reason == "completed"
    )
    return row


def _fresh_sequence(modes: list[str]) -> bool:
    """The first engaged frame after the restart was preceded by off, then armed."""
    if "engaged" not in modes:
        return False
    head = modes[: modes.index("engaged")]
    return "armed" in head and "off" in head[: head.index("armed")]


def gateway_restarted(out: Path, kill_step: int = 60) -> Row:
    hooks = KillHooks("gateway", kill_step, restart=True)
    try:
        result = run(out, hooks, layout="processes", deadline_s=DEADLINE_S, steps=kill_step + 80)
    finally:
        hooks.close()
    row = _restart_row(hooks, result.exit_reason, result.metrics, "gateway")
    row.passed = row.passed and row.observed["ecu_exit_code"] == "can_timeout"
    return row


# -- hostile Zenoh input (issue 13) -------------------------------------------------------------
GIANT = "9" * 400  # no double holds it (OverflowError in float())
VAST = "9" * 5000  # beyond Python's int digit limit (ValueError while parsing)


class GiantNumberHooks(Hooks):
    """At step `at`, an insider (the run's own credentials) publishes a command and states whose
    numbers no reader can hold, and sends such a config change; every worker must go on."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at = at
        self.config_errors: list[str] = []

    def step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        if k != self.at:
            return True
        credentials = context.components.spec.credentials
        assert credentials is not None, "an embedded run has per-run credentials"
        ports = list(context.components.spec.ports.values())
        keys = context.keys
        for user, key, payload in (
            ("controller", keys.nmpc_cmd, _command_with(k + 1, GIANT)),
            ("plant", keys.plant_state, _state_with(k + 1, GIANT)),
            ("plant", keys.plant_state, _state_with(k + 1, VAST)),
        ):
            with open_session(credentials.secure(loopback(None, ports), user)) as session:
                _wait_peers(session)
                session.put(key, payload)
                if user == "plant":
                    change = b'{"type":"config","version":1,"changes":{"Ts":%s}}' % GIANT.encode()
                    for reply in session.get(keys.nmpc_config, payload=change, timeout=10.0):
                        if reply.ok is not None:
                            self.config_errors.append(
                                decode(reply.ok.payload.to_bytes(), ConfigMessage).error
                            )
        return True


def _command_with(seq: int, digits: str) -> bytes:
    text = encode(Command(seq=seq, t=seq * TS, u=(0.5, 0.0, 0.0))).decode()
    return text.replace('"v_f":0.5', f'"v_f":{digits}').encode()


def _state_with(seq: int, digits: str) -> bytes:
    text = encode(PlantState(seq=seq, t=seq * TS, x=(0.0,) * 6)).decode()
    return text.replace('"x_t":0.0', f'"x_t":{digits}').encode()


def _wait_peers(session: zenoh.Session) -> None:
    wait_until(lambda: len(list(session.info.peers_zid())) >= 3, 10.0)


def giant_numbers(out: Path, steps: int = 60, at: int = 15) -> Row:
    """One command and two states with giant integers mid-run: the run completes engaged, every
    later state is answered, no worker died (issue 13: they killed the gateway core, the
    recorder and the controller's state worker)."""
    hooks = GiantNumberHooks(at)
    result = run(out, hooks, steps=steps)
    link = result.metrics["link"]
    last = hooks.records[-1].applied if hooks.records else None
    row = Row(
        "a command and plant states with 400/5000-digit integers, and such a config change",
        "rejected with a reason; the run completes engaged, no command missing after it",
        {
            "exit_reason": result.exit_reason,
            "ecu_state": last.state if last else None,
            "commands_missing": link["commands_missing"],
            "config_errors": hooks.config_errors,
        },
    )
    row.passed = (
        result.exit_reason == "completed"
        and row.observed["ecu_state"] == "engaged"
        and link["commands_missing"] == 0
        and len(hooks.config_errors) == 2
        and all("too large" in error for error in hooks.config_errors)
    )
    return row


class StrangerHooks(Hooks):
    """Sessions without the run's credentials (none, or a guessed password) connect to every
    port of the run and, each step, publish forged commands and far-off states; twice they send
    a config change with a 2-row reference."""

    def __init__(self) -> None:
        super().__init__()
        self.sessions: list[zenoh.Session] = []
        self.peers = 0
        self.replies = 0

    def on_start(self, context: RunContext) -> None:
        super().on_start(context)
        ports = list(context.components.spec.ports.values())
        guessed = with_auth(loopback(None, ports), "controller", "controller-sil-only")
        self.sessions = [open_session(loopback(None, ports)), open_session(guessed)]

    def step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        keys = context.keys
        forged = Command(seq=k + 1, t=(k + 1) * TS, u=(1.7, 0.2, -0.2), solver_status="forged")
        far = PlantState(seq=k + 1, t=1e8, x=(500.0, 500.0, 0.0, 0.0, 0.0, 0.0))
        for session in self.sessions:
            session.put(keys.nmpc_cmd, encode(forged))
            session.put(keys.plant_state, encode(far))
            self.peers = max(self.peers, len(list(session.info.peers_zid())))
            if k in (10, 30):
                change = encode(ConfigMessage(changes={"reference": [[0.0] * 6, [1.0] * 6]}))
                replies = session.get(keys.nmpc_config, payload=change, timeout=1.0)
                self.replies += sum(1 for r in replies if r.ok is not None)
        return True

    def close(self) -> None:
        for session in self.sessions:
            session.close()


def strangers(out: Path, steps: int = 60) -> Row:
    hooks = StrangerHooks()
    try:
        result = run(out, hooks, steps=steps)
    finally:
        hooks.close()
    omega = max(
        (abs(w) for r in hooks.records for w in (r.applied.omega1, r.applied.omega2)), default=0.0
    )
    row = Row(
        "strangers on the run's loopback ports publish forged commands/states, query config",
        "refused at the transport (per-run credentials): no peer, no reply, no effect",
        {
            "exit_reason": result.exit_reason,
            "stranger_peers": hooks.peers,
            "stranger_replies": hooks.replies,
            "duplicate_commands": result.metrics["link"]["duplicate_commands"],
            "max_abs_omega": rounded(omega),
        },
    )
    row.passed = (
        result.exit_reason == "completed"
        and hooks.peers == 0
        and hooks.replies == 0
        and row.observed["duplicate_commands"] == 0
        and omega < 0.05  # the forged 0.2 rad/s never applied
    )
    return row
