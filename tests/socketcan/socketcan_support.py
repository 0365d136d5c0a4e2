"""Helpers for the tests on a real kernel CAN stack: is vcan0 there, the gateway as a process,
a controller stand-in on Zenoh loopback, candump captures and the kernel's receive lists."""

from __future__ import annotations

import itertools
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can
import pytest
import zenoh

from contract import Command, EcuStatus, KeySpace, decode, encode, loopback
from contract.zenoh_session import open_session
from gateway.ecu_rules import EcuRulesConfig

CHANNEL = os.environ.get("VCAN_CHANNEL", "vcan0")
# The VM emulates its CPU (no KVM, ~20x slower Python, one vCPU shared by the gateway process, the
# test's ECU loop and both Zenoh runtimes): either side can stall for 0.2-0.35 s. Both receiver
# timeouts, the ECU's (can_timeout) and the gateway's (--command-timeout, and --ecu-timeout for
# the ECU's own frames), are therefore 1.0 s
# here instead of 0.2 s, so that a stall of the emulator is not read as a fault; the 0.2 s rules
# themselves are tested on the host (tests/gateway, tests/faults), where timing is real.
VM_TIMEOUT_S = 1.0
VM_ECU_RULES = EcuRulesConfig(timeout_s=VM_TIMEOUT_S)
REPO = Path(__file__).resolve().parents[2]
REQUIRE_ENV = "TRACTOR_SIL_REQUIRE_SOCKETCAN"  # set by tools/socketcan-test: skipping = failing
STARTUP_TIMEOUT_S = 240.0  # Python starts ~20x slower in the VM (no KVM), more on a loaded host
CAN_EFF_FLAG = 0x80000000


def vcan_unavailable(channel: str = CHANNEL) -> str | None:
    """Why the tests cannot run here (None: AF_CAN exists and `channel` can be bound)."""
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no socket.AF_CAN"
    try:
        sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        return f"the kernel has no AF_CAN ({exc}); run tools/socketcan-test (boots the vcan VM)"
    try:
        sock.bind((channel,))
    except OSError as exc:
        return (
            f"cannot bind to {channel} ({exc}); create it: "
            f"ip link add dev {channel} type vcan; ip link set up {channel}"
        )
    finally:
        sock.close()
    return None


def require_vcan() -> None:
    """Skip with the reason; fail instead where the tests must run (tools/socketcan-test)."""
    reason = vcan_unavailable()
    if reason is None:
        return
    if os.environ.get(REQUIRE_ENV) == "1":
        pytest.fail(f"SocketCAN tests required here but: {reason}")
    pytest.skip(reason)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def wait_for(condition: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


# ---- the gateway as its own process ---------------------------------------------------------
class GatewayProcess:
    """`tractor-sil gateway --interface socketcan --channel vcan0 --clock realtime
    --command-timeout VM_TIMEOUT_S --ecu-timeout VM_TIMEOUT_S`."""

    def __init__(self, listen_port: int, log_path: Path, clock: str = "realtime") -> None:
        self.listen_port = listen_port
        self.log_path = log_path
        command = [sys.executable, "-m", "sil.cli", "gateway", "--interface", "socketcan"]
        command += ["--channel", CHANNEL, "--clock", clock, "--listen", str(listen_port)]
        command += ["--command-timeout", str(VM_TIMEOUT_S), "--ecu-timeout", str(VM_TIMEOUT_S)]
        self._log = log_path.open("w")
        self.proc = subprocess.Popen(command, cwd=REPO, stdout=self._log, stderr=self._log)

    def log(self) -> str:
        if not self._log.closed:  # after stop() the file is closed but complete
            self._log.flush()
        return self.log_path.read_text()

    def check_running(self) -> None:
        if self.proc.poll() is not None:
            raise AssertionError(f"gateway exited with {self.proc.returncode}:\n{self.log()}")

    def kill(self) -> float:
        """SIGKILL; returns the wall time (the clock of kernel frame timestamps) of the kill."""
        t_kill = time.time()
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)
        return t_kill

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=30)
        self._log.close()
        return self.proc.returncode


# ---- the controller stand-in: liveliness token and recorded commands on Zenoh loopback -------
def recorded_commands(n: int) -> list[tuple[float, float, float]]:
    """A command sequence (v_f, omega1, omega2) like the NMPC's on the paper's first turn: speed
    up to 1.2 m/s, then steer left while the articulation follows. Distinct values per step, so
    each frame on the bus can be matched to the command it carries."""
    out = []
    for k in range(n):
        v_f = min(1.2, 0.3 + 0.05 * k)
        omega2 = 0.0 if k < 10 else min(0.2, 0.01 * (k - 9))
        omega1 = 0.0 if k < 15 else min(0.15, 0.005 * (k - 14))
        out.append((round(v_f, 3), round(omega1, 4), round(omega2, 4)))
    return out


@dataclass
class Controller:
    """A Zenoh peer on loopback that connects to the gateway, holds the controller's liveliness
    token, publishes commands every `period_s` from a thread and collects ecu/status."""

    gateway_port: int
    keys: KeySpace = field(default_factory=KeySpace)
    period_s: float = 0.05
    statuses: list[EcuStatus] = field(default_factory=list)
    sent: list[Command] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.session = open_session(loopback(None, [self.gateway_port]))
        self._token: zenoh.LivelinessToken | None = None
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._status_sub = self.session.declare_subscriber(
            self.keys.ecu_status, lambda sample: self._on_status(sample)
        )

    def _on_status(self, sample: zenoh.Sample) -> None:
        status = decode(sample.payload.to_bytes(), EcuStatus)
        with self._lock:
            self.statuses.append(status)

    def last_status(self) -> EcuStatus | None:
        with self._lock:
            return self.statuses[-1] if self.statuses else None

    def wait_for_gateway(self, gateway: GatewayProcess) -> None:
        key = self.keys.alive("gateway")

        def gateway_alive() -> bool:
            gateway.check_running()
            return any(r.ok is not None for r in self.session.liveliness().get(key, timeout=1.0))

        wait_for(gateway_alive, STARTUP_TIMEOUT_S, "the gateway's liveliness token")

    def start(self, commands: Sequence[tuple[float, float, float]]) -> None:
        """Token up, then one command per period (the last one repeated until `stop_commands`)."""
        self._token = self.session.liveliness().declare_token(self.keys.alive("controller"))
        self._stop.clear()
        self._thread = threading.Thread(target=self._publish, args=(list(commands),), daemon=True)
        self._thread.start()

    def _publish(self, commands: list[tuple[float, float, float]]) -> None:
        t0 = time.monotonic()
        seq = 0
        while not self._stop.is_set():
            u = commands[min(seq, len(commands) - 1)]
            command = Command(seq=seq, t=seq * self.period_s, u=u)
            self.session.put(self.keys.nmpc_cmd, encode(command))
            with self._lock:
                self.sent.append(command)
            seq += 1
            self._stop.wait(max(0.0, t0 + seq * self.period_s - time.monotonic()))

    def stop_commands(self) -> None:
        """The stream stops, the token stays (the gateway then sends off / command_timeout)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def close(self) -> None:
        self.stop_commands()
        if self._token is not None:
            self._token.undeclare()
        self._status_sub.undeclare()
        self.session.close()


# ---- captures -------------------------------------------------------------------------------
class Candump:
    """`candump -L` (can-utils) writing a log file; read back with python-can's LogReader."""

    def __init__(self, path: Path, channel: str = CHANNEL) -> None:
        self.path = path
        self._out = path.open("w")
        self.proc = subprocess.Popen(["candump", "-L", channel], stdout=self._out)
        time.sleep(0.5)  # candump binds before the first frame we care about

    def stop(self) -> list[can.Message]:
        time.sleep(0.2)  # let the last frames be written
        self.proc.send_signal(signal.SIGINT)
        self.proc.wait(timeout=10)
        self._out.close()
        return list(can.LogReader(str(self.path)))


def filter_matches(can_id: int) -> list[int]:
    """The kernel's per-socket 'matches' counters of CAN_RAW filters on exactly `can_id` (29-bit):
    what the kernel delivered to those sockets. An exact data-frame filter (EFF and RTR bits in
    the mask) sits in the kernel's single-ID list rcvlist_eff; other masks in rcvlist_fil."""
    wanted = f"{can_id | CAN_EFF_FLAG:08x}"
    counts = []
    lists = ("rcvlist_eff", "rcvlist_fil")
    lines = [ln for name in lists for ln in Path(f"/proc/net/can/{name}").read_text().splitlines()]
    for line in lines:
        parts = line.split()
        if len(parts) >= 7 and parts[0] == CHANNEL and parts[1] == wanted:
            counts.append(int(parts[5]))
    return counts


def intervals(messages: Sequence[can.Message]) -> list[float]:
    return [b.timestamp - a.timestamp for a, b in itertools.pairwise(messages)]


def median(values: Sequence[float]) -> float:
    ordered = sorted(values)
    return ordered[len(ordered) // 2]


# ---- the tractor side: virtual ECU (+ plant) in real time on vcan0 ---------------------------
@dataclass
class EcuRun:
    """Real-time cycles of VirtualEcu (and optionally the FMU plant) at `period_s` wall time."""

    ecu: object  # sil.virtual_ecu.VirtualEcu
    plant: object | None = None  # sil.fmu_plant.FmuPlant
    period_s: float = 0.05
    # ArticulatedState (+ EcuSession) every `state_every` cycles: its DBC cycle is 100 ms. At
    # 50 ms the VM's one emulated CPU spent on them what the gateway needed for its commands.
    state_every: int = 2
    outputs: list[tuple[float, object]] = field(default_factory=list)  # (now, EcuOutput)
    t0: float = field(default_factory=time.monotonic)

    def run(
        self,
        seconds: float,
        until: Callable[[], bool] | None = None,
        each_cycle: Callable[[], None] | None = None,
    ) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until is not None and until()):
            if each_cycle is not None:
                each_cycle()  # in this thread: a second Python thread would starve the VM's CPU
            now = time.monotonic() - self.t0
            self.ecu.receive(now)
            if len(self.outputs) % self.state_every == 0:
                self.ecu.send_state(now, *self._measured())
            out = self.ecu.inputs(now)
            self.outputs.append((now, out))
            if self.plant is not None:
                self.plant.set_inputs(out.v_f, out.omega1, out.omega2)
                self.plant.do_step(self.period_s)
            time.sleep(max(0.0, self.t0 + now + self.period_s - time.monotonic()))

    def _measured(self) -> tuple[float, float, float]:
        if self.plant is None:
            return 0.01, -0.02, self.outputs[-1][1].v_f if self.outputs else 0.0
        x = self.plant.state()  # x_t, y_t, theta_r, gamma, beta, phi
        return float(x[3]), float(x[5]), self.outputs[-1][1].v_f if self.outputs else 0.0

    def states(self) -> list[str]:
        return [out.state for _, out in self.outputs]

    def transitions(self) -> list[tuple[str, str]]:
        """(state, exit code) each time either changed: what an assertion message should show."""
        seen: list[tuple[str, str]] = []
        for _, out in self.outputs:
            if not seen or seen[-1] != (out.state, out.exit_code):
                seen.append((out.state, out.exit_code))
        return seen
