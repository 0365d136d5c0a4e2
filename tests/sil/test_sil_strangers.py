"""Strangers in the embedded loop (issue 13): a real Zenoh session in the test's namespace finds the
run's ports and publishes forged states and commands and sends config queries; with the run's
per-run credentials it cannot join, so none of it has any effect. An insider holding the run's
credentials does get through (the stranger reached the right ports: the check bites)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import zenoh

from contract import (
    Command,
    ConfigMessage,
    PlantState,
    decode,
    encode,
    loopback,
)
from contract.zenoh_config import with_auth
from contract.zenoh_session import open_session
from sil.plant_node import StepRecord
from sil.runner import RunConfig, RunContext, RunHooks, run_sil

STEPS = 40
FORGED_STATUS = "forged"


class Strangers(RunHooks):
    def __init__(self) -> None:
        self.sessions: list[zenoh.Session] = []
        self.config_replies: list[bytes] = []
        self.insider_replies: list[ConfigMessage] = []
        self.peers_seen: list[int] = []

    def on_start(self, context: RunContext) -> None:
        ports = list(context.components.spec.ports.values())
        credentials = context.components.spec.credentials
        assert credentials is not None
        # No credentials at all, and the controller's name with a guessed password.
        anonymous = loopback(None, ports)
        guessed = with_auth(loopback(None, ports), "controller", "controller-sil-only")
        self.sessions = [open_session(anonymous), open_session(guessed)]
        insider = open_session(credentials.secure(loopback(None, ports), "gateway"))
        try:
            for _ in range(100):  # an insider with the run's secret joins and is answered
                replies = [r.ok for r in insider.get(context.keys.nmpc_config, timeout=5.0) if r.ok]
                if replies:
                    self.insider_replies.append(
                        decode(replies[0].payload.to_bytes(), ConfigMessage)
                    )
                    break
        finally:
            insider.close()

    def on_step(self, k: int, context: RunContext, record: StepRecord) -> bool:
        keys = context.keys
        for session in self.sessions:
            forged = Command(
                seq=k + 1, t=(k + 1) * 0.1, u=(1.7, 0.2, -0.2), solver_status=FORGED_STATUS,
                solve_ms=0.1,
            )  # fmt: skip
            session.put(keys.nmpc_cmd, encode(forged))
            session.put(keys.nmpc_cmd, encode(Command(seq=k, t=k * 0.1, u=(1.7, 0.0, 0.0))))
            far = PlantState(seq=k + 1, t=1e8, x=(500.0, 500.0, 0.0, 0.0, 0.0, 0.0))
            session.put(keys.plant_state, encode(far))
            self.peers_seen.append(len(list(session.info.peers_zid())))
        if k in (10, 20):
            change = ConfigMessage(changes={"reference": [[0.0] * 6, [1.0] * 6]})
            for session in self.sessions:
                for reply in session.get(keys.nmpc_config, payload=encode(change), timeout=1.0):
                    if reply.ok is not None:
                        self.config_replies.append(bytes(reply.ok.payload.to_bytes()))
        return True

    def close(self) -> None:
        for session in self.sessions:
            session.close()


def test_strangers_cannot_steer_an_embedded_run(tmp_path: Path) -> None:
    hooks = Strangers()
    try:
        result = run_sil(RunConfig(out=tmp_path / "run", steps=STEPS, progress=False), hooks)
    finally:
        hooks.close()
    assert hooks.insider_replies and hooks.insider_replies[0].ok  # the ports were the right ones
    assert hooks.peers_seen and max(hooks.peers_seen) == 0  # no stranger ever joined
    assert hooks.config_replies == []  # no query reached the controller
    assert result.exit_reason == "completed"
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["link"]["commands_missing"] == 0
    assert metrics["link"]["duplicate_commands"] == 0
    assert metrics["timing"]["solve_ms"]["p99"] > 0.1  # the controller's own solve times
    csv = (tmp_path / "run" / "trajectory.csv").read_text()
    assert FORGED_STATUS not in csv
    mcap = (tmp_path / "run" / "run.mcap").read_bytes()
    assert FORGED_STATUS.encode() not in mcap and b"1e8" not in mcap
    rows = [line.split(",") for line in csv.splitlines()[1:]]
    applied = [(float(r[9]), float(r[10]), float(r[11])) for r in rows]
    assert all(v != 1.7 for v, _, _ in applied)  # the forged speed was never applied
    assert max(abs(w) for _, w1, w2 in applied for w in (w1, w2)) < 0.05  # nor its 0.2 rad/s
    beta = [abs(float(r[5])) for r in rows]
    assert max(beta) < math.radians(10.0)


def test_run_credentials_are_private_and_removed(tmp_path: Path) -> None:
    seen: dict[str, object] = {}

    class Look(RunHooks):
        def on_start(self, context: RunContext) -> None:
            credentials = context.components.spec.credentials
            assert credentials is not None
            seen["dir"] = credentials.directory
            seen["dir_mode"] = credentials.directory.stat().st_mode & 0o777
            seen["file_mode"] = credentials.dictionary.stat().st_mode & 0o777
            seen["users"] = sorted(credentials.passwords)

    run_sil(RunConfig(out=tmp_path / "run", steps=3, progress=False), Look())
    assert seen["dir_mode"] == 0o700 and seen["file_mode"] == 0o600
    assert seen["users"] == ["controller", "gateway", "plant"]
    assert not Path(str(seen["dir"])).exists()  # removed with the run
