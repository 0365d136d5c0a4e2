"""Two `tractor-sil plant` runs in a row against one running controller and gateway: each run
has its own run id, so the second one resets the gateway's lockstep clock and engage sequence
and the controller's guidance instead of ending never_engaged; a late sample of the first run
changes nothing in the second."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import zenoh
from polling import wait_for

from contract import KeySpace, PlantState, encode, loopback
from contract.zenoh_session import open_session
from controller.config import NmpcConfig
from controller.service import NmpcService
from gateway.bridge import Gateway, GatewayConfig
from gateway.bus import BusConfig
from gateway.core import CoreConfig
from sil.runner import RunConfig, run_sil

STEPS = 30
KEYS = KeySpace(vehicle_id="secondrun")


def _plant_run(out: Path, ports: tuple[int, int], channel: str) -> dict:
    config = RunConfig(
        out=out,
        layout="external",
        steps=STEPS,
        horizon=20,
        can_interface="virtual",
        can_channel=channel,
        vehicle_id=KEYS.vehicle_id,
        plant_zenoh=loopback(None, list(ports)),
        progress=False,
    )
    return run_sil(config).metrics


def test_two_plant_runs_against_one_gateway_and_controller_both_complete(
    tmp_path: Path, free_port: Callable[[], int]
) -> None:
    controller_port, gateway_port, channel = free_port(), free_port(), f"second-{free_port()}"
    controller_session = open_session(loopback(controller_port))
    gateway = Gateway(
        GatewayConfig(
            keys=KEYS,
            zenoh_config=loopback(gateway_port, [controller_port]),
            bus=BusConfig("virtual", channel),
            clock="lockstep",
            core=CoreConfig(auto_reengage=True),
        )
    )
    try:
        with NmpcService(controller_session, NmpcConfig(N=20), keys=KEYS) as service:
            gateway.start()
            first = _plant_run(tmp_path / "first", (controller_port, gateway_port), channel)
            late_first_run = PlantState(seq=5, t=0.5, x=(0.0,) * 6, run=gateway.runs.current)
            second = _plant_run(tmp_path / "second", (controller_port, gateway_port), channel)
            _publish_late((controller_port, gateway_port), late_first_run)
            assert wait_for(lambda: service.status()["old_run_samples"] == 1)
            assert wait_for(lambda: gateway.runs.old_samples == 1)
            stats = service.status()
    finally:
        gateway.stop()
        controller_session.close()
    for metrics in (first, second):
        assert metrics["exit"]["reason"] == "completed", metrics["exit"]
        assert metrics["steps"] == STEPS
        assert metrics["link"]["deadline_misses"] == 0, metrics["link"]
        assert metrics["link"]["commands_missing"] == 0, metrics["link"]
    assert gateway.runs.new_runs == 1 and stats["new_runs"] == 1  # the late state reset nothing
    # Both runs start from the same state against a reset loop: the same tracking, step by step.
    assert second["tracking"] == first["tracking"]
    assert second["link"]["frames_rejected"] == 0


def _publish_late(ports: tuple[int, int], state: PlantState) -> None:
    with zenoh.open(zenoh.Config.from_json5(loopback(None, list(ports)))) as session:
        session.put(KEYS.plant_state, encode(state))
