"""Fault rows on the inputs of the loop: the NMPC solver failing, garbage on Zenoh, invalid FMU
parameters and inputs (inline layout, lockstep)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from contract import Command, ContractError, decode, loopback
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
    transient.passed = (
        transient.observed["modes"] == ["fallback"] * len(TRANSIENT_CALLS)
        and transient.observed["disengages_before_persistent"] == 0
        and finite
    )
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
    persistent.passed = (
        persistent.observed["fallback_steps"] == 4
        and first_stop == PERSISTENT_FROM + 4
        and finite
        and stop_t is not None
        and result.exit_reason == "remote_command_timeout"
    )
    return [transient, persistent]


# -- garbage on Zenoh -------------------------------------------------------------------------
GOOD_STATE = {"seq": 10**6, "t": 1.0, "x": [0.0] * 6, "u_applied": [0.0] * 3}


def _bad_payloads() -> dict[str, list[bytes]]:
    state = {"type": "plant_state", "version": 1, **GOOD_STATE}
    cmd = {"type": "command", "version": 1, "seq": 10**6, "t": 1.0, "u": [1.0, 0.0, 0.0]}
    cmd |= {"mode": "track", "solver_status": "x", "solve_ms": 1.0, "failures": 0}
    return {
        "plant_state": [
            b"\xff\xfe not json",
            json.dumps({**state, "version": 2}).encode(),
            json.dumps(state).replace("0.0]", "NaN]", 1).encode(),
            json.dumps({**state, "x": [1e9] + [0.0] * 5}).encode(),  # out of range
            json.dumps({**state, "x": [0.0] * 5}).encode(),  # wrong length
        ],
        "nmpc_cmd": [
            b"",
            json.dumps({**cmd, "version": 0}).encode(),
            json.dumps(cmd).replace("1.0,", "1e999,", 1).encode(),  # inf
            json.dumps({**cmd, "type": "plan"}).encode(),
            json.dumps({**cmd, "u": [1.0, 0.0]}).encode(),
        ],
        "ack": [b"[]", json.dumps({"type": "gateway_ack", "version": 1, "seq": "x"}).encode()],
    }


class GarbageHooks(CommandLog):
    def __init__(self, at_step: int) -> None:
        super().__init__()
        self.at_step = at_step
        self.sent = 0

    def step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        if k != self.at_step:
            return True
        ports = list(context.components.spec.ports.values())
        # An insider: a stranger without the run's credentials could not join at all.
        insider = loopback(None, ports)
        if context.components.spec.credentials is not None:
            insider = context.components.spec.credentials.secure(insider, "plant")
        with open_session(insider) as rogue:
            keys = context.keys
            targets = {"plant_state": keys.plant_state, "nmpc_cmd": keys.nmpc_cmd}
            targets["ack"] = keys.gateway_ack
            import time

            time.sleep(0.3)  # let the routes to every peer come up
            for kind, payloads in _bad_payloads().items():
                for payload in payloads:
                    rogue.put(targets[kind], payload)
                    self.sent += 1
            time.sleep(0.3)
        return True


def zenoh_garbage(out: Path, steps: int = 60, at_step: int = 30) -> Row:
    hooks = GarbageHooks(at_step)
    with LogCounter("tractor_sil.controller", "gateway.bridge", "tractor_sil.plant") as logs:
        result = run(out, hooks, steps=steps)
    counts = result.metrics["link"]["gateway"]
    after = [r for r in hooks.records if r.seq > at_step]
    row = Row(
        "malformed / non-finite / out-of-range / wrong-version Zenoh payloads",
        "each rejected with a clear logged error; the services keep running",
    )
    row.observed = {
        "sent": hooks.sent,
        "logged_errors": len(logs.messages),
        "examples": logs.messages[:3],
        "gateway_commands_rejected": counts.get("commands_rejected", 0),
        "commands_missing": result.metrics["link"]["commands_missing"],
        "engaged_after": all(r.applied.engaged for r in after),
        "run_exit": result.exit_reason,
    }
    row.passed = (
        len(logs.messages) >= hooks.sent
        and row.observed["commands_missing"] == 0
        and row.observed["engaged_after"]
        and result.exit_reason == "completed"
    )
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
