"""NMPC options with the paper's defaults (§4 of ARCHITECTURE.md); every value is validated."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from controller.model import CONTROLLER_MODELS, NU, NX, VehicleParams
from controller.obstacles import Ellipse

SOLVERS = ("baseline", "fast")
REFERENCES = ("path", "time")  # progress along the path as an OCP state, or the paper's clock
MAX_LAG_S = 5.0  # longest servo lag the NMPC models (s)
REGISTERED_SOLVERS: set[str] = set()  # added by controller.guidance.register_solver


def _deg(value: float) -> float:
    return math.radians(value)


@dataclass(frozen=True)
class NmpcConfig:
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    model: str = "trailer"  # "trailer": control the trailer axle; "tractor": the front axle
    solver: str = "baseline"
    Ts: float = 0.1
    N: int = 60
    Q: tuple[float, ...] = (150.0, 300.0, 1.0, 100.0, 1.0, 100.0)
    P: tuple[float, ...] = (150.0, 300.0, 1.0, 100.0, 1.0, 100.0)
    R: tuple[float, ...] = (25.0, 1.0, 1.0)
    gamma_max: float = _deg(60.0)
    phi_max: float = _deg(60.0)
    v_max: float = 2.0
    omega_max: float = _deg(15.0)  # both omega1 and omega2
    dv_max: float = 0.5  # per step
    domega_max: float = _deg(10.0)  # per step
    max_failures: int = 5  # consecutive failed solves before a controlled stop
    obstacles: tuple[Ellipse, ...] = ()  # keep-out ellipses (paper §3), none by default
    max_iter: int = 200  # IPOPT iteration cap of the baseline (a capped solve counts as failed)
    # "path" (default): the contouring formulation that follows progress along the path;
    # "time": the paper's sample per step (the built-in paper-field states it: the paper's numbers)
    reference: str = "path"
    allow_reverse: bool = False  # False: v_f >= 0 in the OCP (both formulations)
    beta_max: float = _deg(60.0)  # |beta| bound in the OCP; a plant beyond it is stopped
    contour_weight: float = 300.0  # path formulation: lateral error of the controlled point
    lag_weight: float = 150.0  # path formulation: along-path error against the progress state
    speed_weight: float = 20.0  # path formulation: (progress rate - planned speed at s)^2
    standstill_steer_weight: float = 50.0  # extra omega^2 cost near v_f = 0 (no steering at rest)
    progress_dv_max: float = 0.05  # per step change of the progress rate (m/s)
    # The plant's servo lags (tau_gamma, tau_phi, tau_v in s) in the NMPC's own model: any > 0
    # adds the states [gamma_cmd, phi_cmd, v_act] after the others; all 0 = the paper's model.
    lags: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # Time formulation: v_f penalised against the reference's own front speed at each node,
    # (u - u_ref)' R (u - u_ref) with u_ref = (v_ref, 0, 0) (controller/steady_turn.py); False:
    # the paper's u' R u (u_ref = 0), whose speed cost makes the vehicle lag and slow early.
    speed_feedforward: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, VehicleParams):
            raise ValueError(f"NmpcConfig.vehicle must be VehicleParams, got {self.vehicle!r}")
        _check_choice("model", self.model, CONTROLLER_MODELS)
        _check_choice("solver", self.solver, (*SOLVERS, *sorted(REGISTERED_SOLVERS)))
        _check_positive("Ts", self.Ts)
        if not isinstance(self.N, int) or isinstance(self.N, bool) or not 1 <= self.N <= 500:
            raise ValueError(f"NmpcConfig.N must be an integer in [1, 500], got {self.N!r}")
        _check_weights("Q", self.Q, NX)
        _check_weights("P", self.P, NX)
        _check_weights("R", self.R, NU)
        _check_choice("reference", self.reference, REFERENCES)
        if not isinstance(self.allow_reverse, bool):
            raise ValueError(f"NmpcConfig.allow_reverse must be a bool, got {self.allow_reverse!r}")
        for name in ("contour_weight", "lag_weight", "speed_weight", "standstill_steer_weight"):
            _check_weights(name, (getattr(self, name),), 1)
        for name in ("v_max", "omega_max", "dv_max", "domega_max", "progress_dv_max"):
            _check_positive(name, getattr(self, name))
        for name in ("gamma_max", "phi_max", "beta_max"):
            value = getattr(self, name)
            _check_positive(name, value)
            if value >= math.pi / 2:
                raise ValueError(f"NmpcConfig.{name} must be < pi/2 rad, got {value}")
        if self.vehicle.L_r + self.vehicle.L_f * math.cos(self.gamma_max) <= 0.0:
            raise ValueError("NmpcConfig: L_r + L_f cos(gamma_max) must be > 0 (model singular)")
        if not isinstance(self.max_failures, int) or self.max_failures < 1:
            raise ValueError(
                f"NmpcConfig.max_failures must be an integer >= 1, got {self.max_failures!r}"
            )
        if self.max_failures >= self.N:
            raise ValueError(
                f"NmpcConfig.max_failures must be < N (the fallback plan has N steps), "
                f"got {self.max_failures} with N={self.N}"
            )
        if not isinstance(self.obstacles, tuple) or not all(
            isinstance(o, Ellipse) for o in self.obstacles
        ):
            raise ValueError("NmpcConfig.obstacles must be a tuple of Ellipse")
        _check_lags(self.lags)
        if not isinstance(self.speed_feedforward, bool):
            raise ValueError(
                f"NmpcConfig.speed_feedforward must be a bool, got {self.speed_feedforward!r}"
            )
        if self.speed_feedforward and self.reference == "path":
            raise ValueError(
                "NmpcConfig.speed_feedforward is for the time formulation (reference='time'); "
                "the path formulation has its own speed target"
            )
        if (
            not isinstance(self.max_iter, int)
            or isinstance(self.max_iter, bool)
            or self.max_iter < 1
        ):
            raise ValueError(f"NmpcConfig.max_iter must be an integer >= 1, got {self.max_iter!r}")

    @property
    def lagged(self) -> bool:
        """The NMPC predicts through the servo lags (three more states)."""
        return any(tau > 0 for tau in self.lags)

    def updated(self, **changes: Any) -> NmpcConfig:
        """A validated copy with some options changed (unknown names are an error)."""
        known = {f.name for f in fields(self)}
        unknown = set(changes) - known
        if unknown:
            raise ValueError(
                f"NmpcConfig: unknown option(s) {sorted(unknown)}; known: {sorted(known)}"
            )
        return replace(self, **changes)


def _check_lags(lags: object) -> None:
    ok = isinstance(lags, tuple) and len(lags) == 3
    for tau in lags if ok else ():
        bad = isinstance(tau, bool) or not isinstance(tau, int | float)
        ok = ok and not bad and math.isfinite(tau) and 0 <= tau <= MAX_LAG_S
    if not ok:
        raise ValueError(
            f"NmpcConfig.lags must be (tau_gamma, tau_phi, tau_v) in [0, {MAX_LAG_S:g}] s, "
            f"got {lags!r}"
        )


def _check_choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"NmpcConfig.{name} must be one of {choices}, got {value!r}")


def _check_positive(name: str, value: object) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"NmpcConfig.{name} must be a finite number, got {value!r}")
    if value <= 0:
        raise ValueError(f"NmpcConfig.{name} must be > 0, got {value}")


def _check_weights(name: str, values: tuple[float, ...], size: int) -> None:
    if len(values) != size:
        raise ValueError(f"NmpcConfig.{name} needs {size} weights, got {len(values)}")
    for w in values:
        if not isinstance(w, int | float) or not math.isfinite(w) or w < 0:
            raise ValueError(f"NmpcConfig.{name} weights must be finite and >= 0, got {values!r}")
