"""A scenario as one `nmpc/config` change: what the controller service needs of a scenario file
(its options, vehicle, obstacles and the reference rows) for a controller on another machine.

The service never reads scenario files (ARCHITECTURE §2): the sender resolves the scenario and the
change carries plain values. It must fit one Zenoh payload (contract.codec.MAX_PAYLOAD_BYTES);
a path too long for that is refused here, naming its size.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from contract import ConfigMessage, encode
from contract.codec import MAX_PAYLOAD_BYTES
from scenario.errors import ScenarioError
from scenario.scenario import Scenario


def controller_changes(scenario: Scenario, **overrides: object) -> dict[str, Any]:
    """`changes` of a ConfigMessage that configures the service for `scenario` (plus the
    command line's `overrides` of NmpcConfig options); ScenarioError if it cannot be sent."""
    if scenario.realistic:  # the service would steer by the true state, not by the sensors
        raise ScenarioError(
            f"{scenario.label} has realistic sensors: its sensed controller runs inside "
            "`tractor-sil run` only"
        )
    config = scenario.nmpc_config(**overrides)
    rows = scenario.reference(config.Ts).states()
    changes: dict[str, Any] = {
        "scenario": scenario.label,
        "model": config.model,
        "solver": config.solver,
        "N": config.N,
        "v_max": config.v_max,
        "formulation": config.reference,
        "allow_reverse": config.allow_reverse,
        "speed_feedforward": config.speed_feedforward,
        "vehicle": dataclasses.asdict(config.vehicle),
        "obstacles": [
            {**dataclasses.asdict(o), "bodies": list(o.bodies)} for o in config.obstacles
        ],
        "reference": rows.tolist(),
    }
    size = len(encode(ConfigMessage(changes=changes)))
    if size > MAX_PAYLOAD_BYTES:
        raise ScenarioError(
            f"{scenario.label}: its reference ({len(rows)} rows) makes a config payload of "
            f"{size / 1e6:.1f} MB, over the contract's {MAX_PAYLOAD_BYTES / 1e6:.1f} MB; start the "
            "controller with `tractor-sil controller --scenario FILE` on its machine instead"
        )
    return changes
