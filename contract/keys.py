"""Zenoh key expressions of one vehicle, under a configurable prefix `<prefix>/<vehicle-id>/`."""

from __future__ import annotations

import re
from dataclasses import dataclass

from contract.errors import ContractError

# One key chunk: no wildcards, no separators, no Zenoh-reserved characters.
_CHUNK = re.compile(r"^[A-Za-z0-9_\-]+$")
COMPONENTS = ("plant", "controller", "gateway", "ecu")


@dataclass(frozen=True)
class KeySpace:
    prefix: str = "tractor"
    vehicle_id: str = "sil"

    def __post_init__(self) -> None:
        for chunk in (*self.prefix.split("/"), self.vehicle_id):
            if not _CHUNK.match(chunk):
                raise ContractError(
                    f"key chunk {chunk!r} is not allowed: use letters, digits, '_' or '-'"
                )

    @property
    def root(self) -> str:
        return f"{self.prefix}/{self.vehicle_id}"

    @property
    def plant_state(self) -> str:
        return f"{self.root}/plant/state"

    @property
    def plant_measurement(self) -> str:
        """The sensors' readings (contract.measurement), beside the true plant/state."""
        return f"{self.root}/plant/measurement"

    @property
    def nmpc_cmd(self) -> str:
        return f"{self.root}/nmpc/cmd"

    @property
    def nmpc_estimate(self) -> str:
        """The sensed controller's state estimate (contract.measurement.StateEstimate)."""
        return f"{self.root}/nmpc/estimate"

    @property
    def nmpc_plan(self) -> str:
        return f"{self.root}/nmpc/plan"

    @property
    def nmpc_solve(self) -> str:
        return f"{self.root}/nmpc/solve"

    @property
    def nmpc_config(self) -> str:
        return f"{self.root}/nmpc/config"

    @property
    def ecu_status(self) -> str:
        return f"{self.root}/ecu/status"

    @property
    def gateway_ack(self) -> str:
        """Lockstep: the gateway's word that a command's frames are on the bus."""
        return f"{self.root}/gateway/ack"

    def alive(self, component: str) -> str:
        if component not in COMPONENTS:
            raise ContractError(f"unknown component {component!r}; known: {COMPONENTS}")
        return f"{self.root}/alive/{component}"
