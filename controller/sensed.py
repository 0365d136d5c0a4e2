"""Guidance from sensor readings: EKF estimate -> delay-compensated prediction -> NMPC.

Each plant step k (time t = k·Ts) brings a `plant/measurement`; the command computed now takes
effect at t + command_delay_s, so the NMPC starts from the estimate predicted to that instant
(with the commands already sent) and tracks the reference from that step on. Until the first
GNSS fix the command is a standstill; without a valid position for position_timeout_s the
guidance latches its controlled stop. Each piece can be switched off: `compensate=False` hands
the NMPC the estimate as it is (at its time stamp). With the drift estimated (a side slope), the
NMPC tracks its window shifted against the drift: no steady offset."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from contract.measurement import Reading
from controller.config import NmpcConfig
from controller.delay import CommandHistory, Predictor, predict
from controller.estimator import Ekf, EstimatorConfig
from controller.extended_model import WX, WY
from controller.guidance import Command, Guidance
from controller.model import NX
from controller.ocp import LAG_STATES

log = logging.getLogger("tractor_sil.sensed")
NMPC_LAGS = ("auto", "all", "steering", "none")


@dataclass(frozen=True)
class SensingConfig:
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    command_delay_s: float = 0.0  # from computing a command to its taking effect at the valves
    compensate: bool = True  # predict to the instant the command takes effect
    # The time-indexed reference starts this long after the first command: a vehicle at rest
    # cannot follow a reference that is already moving at full speed while its commands are
    # still in the CAN queue and its speed lags (the command delay plus tau_v, typically).
    clock_delay_s: float = 0.0
    # Which of the estimator's servo lags the NMPC's own model has (NmpcConfig.lags): "all",
    # "steering" (tau_gamma, tau_phi: the ones that destabilise; the speed lag is left to
    # clock_delay_s), "none" (the paper's model) or "auto": all with the speed feedforward (it
    # tracks the reference's speed steps, which a modelled tau_v then anticipates), else
    # steering (the paper's speed cost slows early at a turn entry; a modelled tau_v earlier
    # still). See nmpc_config.
    nmpc_lags: str = "auto"
    # The time formulation's speed feedforward (NmpcConfig.speed_feedforward): v_f penalised
    # against the reference's own front speed, not against 0 (the paper's cost slows the vehicle
    # at each turn entry). The path formulation has its own speed target: not applied there.
    speed_feedforward: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.estimator, EstimatorConfig):
            raise ValueError("sensing.estimator must be an EstimatorConfig")
        d = self.command_delay_s
        if isinstance(d, bool) or not isinstance(d, int | float) or not 0 <= d <= 2.0:
            raise ValueError(f"sensing.command_delay_s must be in [0, 2] s, got {d!r}")
        c = self.clock_delay_s
        if isinstance(c, bool) or not isinstance(c, int | float) or not 0 <= c <= 10.0:
            raise ValueError(f"sensing.clock_delay_s must be in [0, 10] s, got {c!r}")
        if not isinstance(self.compensate, bool):
            raise ValueError("sensing.compensate must be true or false")
        if not isinstance(self.speed_feedforward, bool):
            raise ValueError("sensing.speed_feedforward must be true or false")
        if self.nmpc_lags not in NMPC_LAGS:
            raise ValueError(
                f"sensing.nmpc_lags must be one of {NMPC_LAGS}, got {self.nmpc_lags!r}"
            )

    def nmpc_config(self, nmpc: NmpcConfig) -> NmpcConfig:
        """The NMPC for this sensing: the estimator's servo lags (those nmpc_lags names) in its
        model, the servo states from the estimate ("none": the paper's model), and the speed
        feedforward in the time formulation if speed_feedforward."""
        feedforward = self.speed_feedforward and nmpc.reference == "time"
        if feedforward:
            nmpc = nmpc.updated(speed_feedforward=True)
        chosen = self.nmpc_lags
        if chosen == "auto":
            chosen = "all" if feedforward else "steering"
        if chosen == "none":
            return nmpc
        lags = self.estimator.lags
        tau_v = lags.tau_v if chosen == "all" else 0.0
        return nmpc.updated(lags=(lags.tau_gamma, lags.tau_phi, tau_v))


@dataclass(frozen=True)
class Estimate:
    """What the NMPC was handed: the state for time `t_state`, from readings up to `t_est`."""

    t_est: float
    t_state: float
    x: np.ndarray  # the six plant states
    std: np.ndarray  # 1-sigma of the estimate at t_est (six plant states)


class SensedGuidance:
    def __init__(self, guidance: Guidance, config: SensingConfig) -> None:
        self.guidance, self.config = guidance, config
        self.history = CommandHistory()
        vehicle = guidance.config.vehicle
        self.predictor = Predictor(vehicle, config.estimator.lags)
        self.ekf = Ekf(config.estimator, vehicle, self.history, self.predictor)
        self.last_estimate: Estimate | None = None
        self.position_lost = False

    def step(
        self,
        readings: tuple[Reading, ...],
        k: int,
        t: float,
        u_applied: np.ndarray | None = None,
        reference_step: int | None = None,
    ) -> Command:
        """u_applied: the input the ECU reports in force over the last step (None: trust that our
        commands took effect as sent). reference_step: the plant's reference clock for step k
        (None: k; it waits while the ECU is not yet engaged)."""
        if u_applied is not None and k > 0:
            u = np.asarray(u_applied, dtype=float)
            if u.shape == (3,) and np.all(np.isfinite(u)):
                self.history.correct(t - self.guidance.config.Ts, u)
        self.ekf.receive(readings, t)
        delay_steps = round(self.config.command_delay_s / self.guidance.config.Ts)
        t_effect = t + self.config.command_delay_s
        cmd = self._decide(k if reference_step is None else reference_step, t, delay_steps)
        self.history.record(t_effect, cmd.u)
        return cmd

    def _decide(self, k: int, t: float, delay_steps: int) -> Command:
        ekf = self.ekf
        if ekf.x is None:
            return self.guidance.standstill(k, "waiting for a first GNSS fix")
        assert ekf.last_position_t is not None
        if t - ekf.last_position_t > self.config.estimator.position_timeout_s + 1e-9:
            if not self.position_lost:
                log.error("no valid position for %.2f s: controlled stop", t - ekf.last_position_t)
            self.position_lost = True
            self.guidance.stopping = True
        if self.config.compensate:
            t_state = t + self.config.command_delay_s
            x = predict(self.predictor, self.history, ekf.x, ekf.t, t_state)
            step = k + delay_steps
        else:
            t_state, x, step = ekf.t, ekf.x, k
        step = max(0, step - round(self.config.clock_delay_s / self.guidance.config.Ts))
        self.last_estimate = Estimate(ekf.t, t_state, x[:6].copy(), ekf.std[:6])
        if not np.all(np.isfinite(x)) or any(abs(a) >= math.pi / 2 for a in x[3:6]):
            if not self.guidance.stopping:
                log.error("estimate diverged (%s): controlled stop", x[:6])
            self.guidance.stopping = True  # a diverged estimate is no state to steer by
            return self.guidance.standstill(k, "estimate diverged: controlled stop")
        drift = x[WX : WY + 1] if self.config.estimator.estimate_drift else None
        servos = x[NX : NX + LAG_STATES] if self.guidance.config.lagged else None
        return self.guidance.step(x[:NX], step, drift=drift, servos=servos)
