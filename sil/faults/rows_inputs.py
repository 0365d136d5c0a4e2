"""Fault rows on the inputs of the loop: the NMPC solver failing, garbage on Zenoh, invalid FMU
parameters and inputs (inline layout, lockstep)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from contract import (
    INPUT_NAMES,
    STATE_NAMES,
    Command,
    ContractError,
    GatewayAck,
    PlantState,
    decode,
    loopback,
)
from contract.zenoh_session import open_session
from sil.faults.common import Hooks, LogCounter, Row, disengages, rounded, run
from sil.faults.solver import FAILING_SOLVER, register_failing_solver, unregister_failing_solver
from sil.fmu_plant import FmuError
from sil.plant_node import StepRecord
from sil.runner import RunContext, RunError

TRANSIENT_CALLS = (20, 21)  # two failed solves: below max_failures (5)
PERSISTENT_FROM = 60  # every solve from here on returns NaN


class CommandLog(Hooks):
    """Keeps every nmpc/cmd payload the plant's session sees."""

    def on_start(self, context: RunContext) -> None:
        super().on_start(context)
        self.payloads: list[bytes] = []
        self._sub = context.plant.session.declare_subscriber(
            context.keys.nmpc_cmd, lambda s: self.payloads.append(s.payload.to_bytes())
        )

    def commands(self) -> list[Command]:
        return [decode(p, Command) for p in self.payloads]


def nmpc_failure(out: Path, steps: int = 110) -> list[Row]:
    def fails(call: int) -> str | None:
        if call in TRANSIENT_CALLS:
            return "raise"
        return "nan" if call >= PERSISTENT_FROM else None

    made = register_failing_solver(fails)
    hooks = CommandLog()
    try:
        result = run(out, hooks, steps=steps, solver=FAILING_SOLVER, deadline_s=0.3)
    finally:
        unregister_failing_solver()
    commands = sorted(hooks.commands(), key=lambda c: c.seq)
    by_seq = {c.seq: c for c in commands}
    finite = all(np.all(np.isfinite(c.u)) for c in commands)
    offs = disengages(hooks.records)
    transient = Row(
        f"NMPC solve fails {len(TRANSIENT_CALLS)}x (raises), fewer than K=5",
        "no command from the failed solves; fallback plan; tracking goes on",
    )
    transient.observed = {
        "modes": [by_seq[s].mode if s in by_seq else None for s in TRANSIENT_CALLS],
        "failed_calls": made[0].failed_calls[: len(TRANSIENT_CALLS)] if made else [],
        "disengages_before_persistent": sum(1 for t, _ in offs if t < PERSISTENT_FROM * 0.1),
        "all_published_finite": finite,
    }
    transient.passed = transient_passed(transient.observed)
    after = [c for c in commands if c.seq >= PERSISTENT_FROM]
    first_stop = next((c.seq for c in after if c.mode == "stop"), None)
    stop_t = next(
        (r.t for r in hooks.records if r.t >= PERSISTENT_FROM * 0.1 and abs(r.applied.v_f) < 1e-9),
        None,
    )
    persistent = Row(
        "NMPC solve returns non-finite (flagged ok) from step 60 on",
        "no command from it; fallback plan for K-1 steps, then a controlled stop",
    )
    persistent.observed = {
        "fallback_steps": sum(1 for c in after if c.mode == "fallback"),
        "stop_from_seq": first_stop,
        "all_published_finite": finite,
        "ecu_exit_codes": sorted({c for t, c in offs if t >= PERSISTENT_FROM * 0.1}),
        "stopped_after_s": rounded(stop_t - PERSISTENT_FROM * 0.1) if stop_t else None,
        "run_exit": result.exit_reason,
    }
    persistent.passed = persistent_passed(persistent.observed)
    return [transient, persistent]


def transient_passed(observed: dict[str, Any]) -> bool:
    """Every failed solve answered by the fallback plan, nothing disengaged, all finite."""
    return (
        observed["modes"] == ["fallback"] * len(TRANSIENT_CALLS)
        and observed["disengages_before_persistent"] == 0
        and observed["all_published_finite"] is True
    )


def persistent_passed(observed: dict[str, Any], max_failures: int = 5) -> bool:
    """K-1 fallback steps, the stop from the K-th failed solve on, the vehicle stopped, and the
    ECU timing the stream out once the controller stops answering."""
    return (
        observed["fallback_steps"] == max_failures - 1
        and observed["stop_from_seq"] == PERSISTENT_FROM + max_failures - 1
        and observed["all_published_finite"] is True
        and observed["stopped_after_s"] is not None
        and observed["run_exit"] == "remote_command_timeout"
    )


# -- garbage on Zenoh -------------------------------------------------------------------------
@dataclass(frozen=True)
class BadPayload:
    """One hostile payload, where it goes and the reason its receiver must give for refusing it."""

    label: str
    target: str  # "plant_state", "nmpc_cmd" or "ack"
    data: bytes
    reason: str  # a fragment of the ContractError the receiver logs

    def own_refusal(self, expected: type) -> str | None:
        """None when decoding fails for this payload's own reason, else what happened instead."""
        try:
            decode(self.data, expected)
        except ContractError as exc:
            return None if self.reason in str(exc) else f"refused for another reason: {exc}"
        return "accepted"


_STATE = dict(zip(STATE_NAMES, (0.0,) * 6, strict=True))
_INPUTS = dict(zip(INPUT_NAMES, (0.0,) * 3, strict=True))


def _json(**fields: object) -> bytes:
    return json.dumps(fields).encode()


def bad_payloads() -> list[BadPayload]:
    state = {"type": "plant_state", "version": 1, "seq": 10**6, "t": 1.0}
    state |= {"state": _STATE, "u_applied": _INPUTS}
    cmd = {"type": "command", "version": 1, "seq": 10**6, "t": 1.0, "u": {**_INPUTS, "v_f": 1.0}}
    cmd |= {"mode": "track", "solver_status": "x", "solve_ms": 1.0, "failures": 0}
    ack = {"type": "gateway_ack", "version": 1, "seq": 1, "t": 1.0, "counter": 3}
    ack |= {"clamped": [], "counts": {}}
    nan_state = _json(**state).replace(b'"x_t": 0.0', b'"x_t": NaN')
    inf_cmd = _json(**cmd).replace(b'"v_f": 1.0', b'"v_f": 1e999')
    no_phi = {k: v for k, v in _STATE.items() if k != "phi"}
    no_omega2 = {k: v for k, v in cmd["u"].items() if k != "omega2"}  # type: ignore[union-attr]
    return [
        BadPayload("state: not JSON", "plant_state", b"\xff\xfe not json", "not valid UTF-8 JSON"),
        BadPayload(
            "state: version 2", "plant_state", _json(**{**state, "version": 2}), "version 2"
        ),
        BadPayload("state: NaN x_t", "plant_state", nan_state, "non-finite number NaN"),
        BadPayload(
            "state: x_t out of range",
            "plant_state",
            _json(**{**state, "state": {**_STATE, "x_t": 1e9}}),
            "'state' is out of range",
        ),
        BadPayload(
            "state: phi missing",
            "plant_state",
            _json(**{**state, "state": no_phi}),
            "missing field 'state.phi'",
        ),
        BadPayload("cmd: empty", "nmpc_cmd", b"", "not valid UTF-8 JSON"),
        BadPayload("cmd: version 0", "nmpc_cmd", _json(**{**cmd, "version": 0}), "version 0"),
        BadPayload("cmd: v_f inf", "nmpc_cmd", inf_cmd, "'u.v_f' must be finite"),
        BadPayload("cmd: type plan", "nmpc_cmd", _json(**{**cmd, "type": "plan"}), "type 'plan'"),
        BadPayload(
            "cmd: omega2 missing",
            "nmpc_cmd",
            _json(**{**cmd, "u": no_omega2}),
            "missing field 'u.omega2'",
        ),
        BadPayload("ack: a list", "ack", b"[]", "must be a JSON object"),
        BadPayload(
            "ack: seq text", "ack", _json(**{**ack, "seq": "x"}), "'seq' must be an integer"
        ),
    ]


PAYLOAD_TYPES: dict[str, type] = {
    "plant_state": PlantState,
    "nmpc_cmd": Command,
    "ack": GatewayAck,
}


def unexplained(payloads: list[BadPayload], messages: list[str]) -> list[str]:
    """Labels of the payloads whose refusal reason appears in no logged message."""
    return [p.label for p in payloads if not any(p.reason in m for m in messages)]


def garbage_passed(observed: dict[str, Any]) -> bool:
    """The zenoh-garbage row's criterion: every payload refused offline for its own reason and
    logged with that reason by its receiver; not one command lost; engaged and completed."""
    return (
        observed["sent"] > 0
        and not observed["wrong_reason"]
        and not observed["unexplained"]
        and observed["commands_missing"] == 0
        and observed["engaged_after"] is True
        and observed["run_exit"] == "completed"
    )


class GarbageHooks(CommandLog):
    def __init__(self, at_step: int, payloads: list[BadPayload]) -> None:
        super().__init__()
        self.at_step = at_step
        self.bad = payloads
        self.sent = 0

    def step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        if k != self.at_step:
            return True
        ports = list(context.components.spec.ports.values())
        keys = context.keys
        targets = {"plant_state": keys.plant_state, "nmpc_cmd": keys.nmpc_cmd}
        targets["ack"] = keys.gateway_ack
        # Insiders: a stranger without the run's credentials could not join at all, and each
        # key takes puts only from the role that owns it (contract.zenoh_acl).
        owners = {"plant_state": "plant", "nmpc_cmd": "controller", "ack": "gateway"}
        for target, role in owners.items():
            insider = loopback(None, ports)
            if context.components.spec.credentials is not None:
                insider = context.components.spec.credentials.secure(insider, role)
            with open_session(insider) as rogue:
                time.sleep(0.3)  # let the routes to every peer come up
                for payload in (p for p in self.bad if p.target == target):
                    rogue.put(targets[target], payload.data)
                    self.sent += 1
                time.sleep(0.3)
        return True


def zenoh_garbage(out: Path, steps: int = 60, at_step: int = 30) -> Row:
    payloads = bad_payloads()
    hooks = GarbageHooks(at_step, payloads)
    with LogCounter("tractor_sil.controller", "gateway.bridge", "tractor_sil.plant") as logs:
        result = run(out, hooks, steps=steps)
    counts = result.metrics["link"]["gateway"]
    after = [r for r in hooks.records if r.seq > at_step]
    row = Row(
        "malformed / non-finite / out-of-range / wrong-version Zenoh payloads",
        "each rejected for its own reason, logged with that reason; the services keep running",
    )
    row.observed = {
        "sent": hooks.sent,
        "wrong_reason": {
            p.label: why
            for p in payloads
            if (why := p.own_refusal(PAYLOAD_TYPES[p.target])) is not None
        },
        "unexplained": unexplained(payloads, logs.messages),
        "logged_errors": len(logs.messages),
        "examples": logs.messages[:3],
        "gateway_commands_rejected": counts.get("commands_rejected", 0),
        "commands_missing": result.metrics["link"]["commands_missing"],
        "engaged_after": bool(after) and all(r.applied.engaged for r in after),
        "run_exit": result.exit_reason,
    }
    row.passed = garbage_passed(row.observed)
    return row


# -- FMU -------------------------------------------------------------------------------------
def fmu_bad_parameter(out: Path) -> Row:
    row = Row("FMU given an invalid parameter (L_f = -1)", "clear error before the run starts")
    try:
        run(out, Hooks(), steps=20, fmu_params={"L_f": -1.0})
        message = ""
    except (FmuError, RunError, ValueError, ContractError) as exc:
        message = f"{type(exc).__name__}: {exc}"
    row.observed = {"error": message, "outputs_written": (out / "metrics.json").exists()}
    row.passed = "L_f" in message
    return row


class NanInput(Hooks):
    """From step `at` the ECU's v_f reaches the FMU as NaN (a corrupted input path)."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at = at

    def on_start(self, context: RunContext) -> None:
        super().on_start(context)
        fmu = context.plant.plant
        real = fmu.set_inputs

        def set_inputs(v_f: float, omega1: float, omega2: float) -> None:
            bad = len(self.records) >= self.at
            real(float("nan") if bad else v_f, omega1, omega2)

        fmu.set_inputs = set_inputs  # type: ignore[method-assign]


def fmu_bad_input(out: Path, at: int = 25) -> Row:
    row = Row(
        "FMU given a non-finite input mid-run",
        "the FMI error surfaced as a clear message; run stops cleanly; partial outputs kept",
    )
    result = run(out, NanInput(at), steps=60)
    saved = np.load(out / "trajectory.npz")
    row.observed = {
        "run_exit": result.exit_reason,
        "steps_kept": len(saved["time"]),
        "metrics_written": (out / "metrics.json").exists(),
    }
    row.passed = (
        result.exit_reason.startswith("fmu_error")
        and "fmi2SetReal" in result.exit_reason
        and row.observed["steps_kept"] == at
    )
    return row
