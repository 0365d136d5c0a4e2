"""The controller and the gateway of a run, as threads here or as child processes, each of which
can be stopped, killed and started again (what the fault injection needs)."""

from __future__ import annotations

import logging
import signal
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass

import can
import numpy as np

from contract import KeySpace, loopback
from contract.zenoh_session import open_session
from controller.config import NmpcConfig
from controller.sensed import SensingConfig
from controller.service import NmpcService
from gateway.bridge import Gateway, GatewayConfig
from gateway.bus import BusConfig, open_bus
from gateway.codec import CanCodec
from gateway.core import CoreConfig
from sil.credentials import RunCredentials

log = logging.getLogger("tractor_sil.components")
BusWrapper = Callable[[can.BusABC], can.BusABC]


def mesh(ports: dict[str, int], name: str, credentials: RunCredentials | None = None) -> str:
    """Each session listens on its port and connects to the sessions listed before it; with
    credentials, it authenticates as `name` and admits only the run's own components."""
    names = list(ports)
    config = loopback(ports[name], [ports[n] for n in names[: names.index(name)]])
    return config if credentials is None else credentials.secure(config, name)


@dataclass(frozen=True)
class ComponentSpec:
    layout: str  # inline | processes | external
    mode: str  # lockstep | realtime
    controller: str
    solver: str
    scenario: str
    horizon: int
    nmpc: NmpcConfig
    keys: KeySpace
    bus: BusConfig
    ports: dict[str, int]
    wrap_gateway_bus: BusWrapper | None = None  # inline only: e.g. a fault-injecting bus
    sensing: SensingConfig | None = None  # the controller steers by measurements (processes:
    # the child derives the same from the scenario, see realistic)
    realistic: bool = False  # the scenario has realistic sensors (processes: --robust on/off)
    credentials: RunCredentials | None = None  # per-run Zenoh user/password of each component
    reference: np.ndarray | None = None  # inline: the scenario's state references


class Components:
    def __init__(self, spec: ComponentSpec) -> None:
        self.spec = spec
        self._service: NmpcService | None = None
        self._controller_session = None
        self.gateway: Gateway | None = None
        self._gateway_bus: can.BusABC | None = None
        self.processes: dict[str, subprocess.Popen[bytes]] = {}
        self.last_gateway_counts: dict[str, int] = {}

    def start(self) -> Components:
        self.start_controller()
        self.start_gateway()
        return self

    # -- controller -----------------------------------------------------------------------
    def start_controller(self) -> None:
        s = self.spec
        if s.layout == "external":
            return
        if s.layout == "processes":
            self._spawn("controller", self._controller_argv())
            return
        self._controller_session = open_session(mesh(s.ports, "controller", s.credentials))
        self._service = NmpcService(
            self._controller_session,
            s.nmpc,
            keys=s.keys,
            scenario=s.scenario,
            reference=s.reference,
            sensing=s.sensing,
        ).start()

    def stop_controller(self, *, kill: bool = False) -> None:
        """kill: SIGKILL the child process (no clean-up at all), as a crash would."""
        if "controller" in self.processes:
            self._end("controller", kill)
        if self._service is not None:
            self._service.close()
            self._service = None
        if self._controller_session is not None:
            self._controller_session.close()
            self._controller_session = None

    # -- gateway --------------------------------------------------------------------------
    def start_gateway(self) -> None:
        s = self.spec
        if s.layout == "external":
            return
        if s.layout == "processes":
            self._spawn("gateway", self._gateway_argv())
            return
        bus = open_bus(s.bus, CanCodec().ecu_ids)
        self._gateway_bus = s.wrap_gateway_bus(bus) if s.wrap_gateway_bus else bus
        config = GatewayConfig(
            keys=s.keys,
            zenoh_config=mesh(s.ports, "gateway", s.credentials),
            bus=s.bus,
            clock=s.mode,
            core=CoreConfig(auto_reengage=True),  # the SIL re-engages by itself (issue 11)
        )
        self.gateway = Gateway(config, bus=self._gateway_bus)
        self.gateway.start()

    def stop_gateway(self, *, kill: bool = False) -> None:
        if "gateway" in self.processes:
            self._end("gateway", kill)
        if self.gateway is not None:
            self.last_gateway_counts = self.gateway.stats()
            self.gateway.stop()
            self.gateway = None
        if self._gateway_bus is not None:
            self._gateway_bus.shutdown()
            self._gateway_bus = None

    def gateway_counts(self) -> dict[str, int] | None:
        """In-process counts, or None when the gateway lives in another process."""
        if self.gateway is not None:
            return self.gateway.stats()
        return self.last_gateway_counts or None

    def close(self) -> None:
        self.stop_gateway()
        self.stop_controller()

    # -- child processes ------------------------------------------------------------------
    def _argv(self, name: str) -> list[str]:
        s = self.spec
        names = list(s.ports)
        argv = [sys.executable, "-m", "sil.cli", name, "--listen", str(s.ports[name])]
        for other in names[: names.index(name)]:
            argv += ["--connect", str(s.ports[other])]
        if s.credentials is not None:  # the path only: the secrets stay in the 0600 file
            argv += ["--auth-file", str(s.credentials.dictionary), "--zenoh-user", name]
        return [*argv, "--prefix", s.keys.prefix, "--vehicle-id", s.keys.vehicle_id]

    def _controller_argv(self) -> list[str]:
        s = self.spec
        return [
            *self._argv("controller"),
            *("--controller", s.controller, "--solver", s.solver),
            *("--scenario", s.scenario, "--horizon", str(s.horizon)),
            *("--reference", s.nmpc.reference, "--v-max", repr(s.nmpc.v_max)),
            *(("--allow-reverse",) if s.nmpc.allow_reverse else ()),
            *(("--robust", "on" if s.sensing is not None else "off") if s.realistic else ()),
            *(
                ("--command-delay", repr(s.sensing.command_delay_s))
                if s.sensing is not None
                else ()
            ),
        ]

    def _gateway_argv(self) -> list[str]:
        s = self.spec
        return [
            *self._argv("gateway"),
            *("--interface", s.bus.interface, "--channel", s.bus.channel, "--clock", s.mode),
            "--auto-reengage",  # the SIL re-engages by itself; the field command does not
        ]

    def _spawn(self, name: str, argv: list[str]) -> None:
        log.info("starting %s: %s", name, " ".join(argv))
        self.processes[name] = subprocess.Popen(argv, stdin=subprocess.DEVNULL)

    def _end(self, name: str, kill: bool) -> None:
        process = self.processes.pop(name)
        if process.poll() is not None:
            return
        process.send_signal(signal.SIGKILL if kill else signal.SIGTERM)
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            log.error("%s did not stop on SIGTERM; killing it", name)
            process.kill()
            process.wait()
