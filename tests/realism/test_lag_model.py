"""Actuator-aware prediction: the NMPC's model through the plant's servo lags (NmpcConfig.lags).

Real parts: the compiled FMU with its servo lags, the fast solver (HPIPM; not JIT-compiled here,
which only changes its speed). Off, the model is the paper's; on, it predicts the FMU's servos,
and it keeps a 0.5 s steering lag stable where the paper's model oscillates off the row."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.estimator import EstimatorConfig
from controller.extended_model import Lags
from controller.fast import FastOptions, FastSolver
from controller.fast_stage import rk4
from controller.guidance import Guidance
from controller.model import STATE_NAMES, controller_dynamics
from controller.ocp import dims, model_function
from controller.reference import scenario_reference
from controller.sensed import NMPC_LAGS, SensingConfig
from sil.fmu_plant import FmuPlant

STEPS = 60  # 6 s: enough for the paper model's oscillation to grow
LAGS = (0.3, 0.2, 0.4)  # tau_gamma, tau_phi, tau_v: three different, so a swap shows


def _inputs(k: int) -> tuple[float, float, float]:
    """A speed ramp with steering steps both ways (what the servos must follow)."""
    w = math.radians(12.0)
    return min(1.5, 0.1 * k), w if k % 20 < 10 else -w, -0.5 * w if k % 14 < 7 else w


def test_lags_off_is_the_paper_model() -> None:
    config = NmpcConfig(reference="time")
    assert not config.lagged and dims(config) == (6, 3, 6)
    assert config == NmpcConfig(reference="time", lags=(0.0, 0.0, 0.0))
    f, paper = model_function(config), controller_dynamics(config.vehicle, "trailer")
    x, u = np.array([1.0, 2.0, 0.3, 0.2, -0.1, 0.15]), np.array([1.2, 0.1, -0.05])
    assert np.array_equal(np.asarray(f(x, u)), np.asarray(paper(x, u)))


@pytest.mark.parametrize("reference", ["time", "path"])
def test_lagged_model_predicts_the_fmu_servos(reference: str) -> None:
    config = NmpcConfig(reference=reference, lags=LAGS)
    nx, nu, _ = dims(config)
    lag_at = nx - 3  # the servo states come last
    lagged = rk4(model_function(config), config.Ts, 4)
    paper = rk4(controller_dynamics(config.vehicle, "trailer"), config.Ts, 4)
    start = dict(zip(STATE_NAMES, (0.0, 0.0, 0.2, 0.1, 0.05, -0.1), strict=True))
    params = dict(zip(("tau_gamma", "tau_phi", "tau_v"), LAGS, strict=True))
    with FmuPlant(None, params=params, initial=start) as plant:
        x6 = plant.state()
        xa = np.zeros(nx)
        xa[:6], xa[lag_at : lag_at + 2] = x6, (x6[3], x6[5])  # servos at rest, speed 0
        xp, worst_lagged, worst_paper = x6.copy(), 0.0, 0.0
        for k in range(40):
            u = _inputs(k)
            plant.set_inputs(*u)
            plant.do_step(config.Ts)
            ua = np.zeros(nu)
            ua[:3] = u
            xa = np.asarray(lagged(xa, ua)).ravel()
            xp = np.asarray(paper(xp, u)).ravel()
            truth = plant.state()
            worst_lagged = max(worst_lagged, float(np.max(np.abs(xa[:6] - truth))))
            worst_paper = max(worst_paper, float(np.max(np.abs(xp - truth))))
        v_act = plant.outputs()["v_act"]
    assert worst_lagged < 2e-3, f"lagged model departs {worst_lagged:.2e} from the FMU"
    assert worst_paper > 20 * worst_lagged  # the lags matter at this size
    assert xa[lag_at + 2] == pytest.approx(v_act, abs=1e-3)


def _late_lateral_error(lag_aware: bool) -> float:
    """Max |e_y| over the last second of 6 s on the first row, from 10 cm off the
    row, with tau_gamma = tau_phi = 0.5 s in the plant; the NMPC is handed the true state and
    its servos (gamma_cmd, phi_cmd integrated from the commands applied, v_act from the FMU)."""
    tau = 0.5
    nmpc = NmpcConfig(solver="fast", N=30, reference="time")
    nmpc = nmpc.updated(lags=(tau, tau, 0.0)) if lag_aware else nmpc
    reference = scenario_reference("paper-field", nmpc.Ts)
    guidance = Guidance(nmpc, reference, FastSolver(nmpc, FastOptions(jit=False)))
    start = dict(zip(STATE_NAMES, reference.states()[0], strict=True))
    start["y_t"] += 0.1
    errors = []
    with FmuPlant(None, params={"tau_gamma": tau, "tau_phi": tau}, initial=start) as plant:
        x = plant.state()
        servo = np.array([x[3], x[5], 0.0])
        for k in range(STEPS):
            x = plant.state()
            errors.append(abs(x[1] - reference.xy[k, 1]))
            servo[2] = plant.outputs()["v_act"]
            cmd = guidance.step(x, k, servos=servo)
            plant.set_inputs(*cmd.u)
            plant.do_step(nmpc.Ts)
            servo[:2] += nmpc.Ts * cmd.u[1:]
    return max(errors[-10:])


def test_lag_aware_nmpc_keeps_a_half_second_steering_lag_stable() -> None:
    last = _late_lateral_error(lag_aware=True)
    assert last < 0.01, f"lag-aware NMPC still {last * 100:.1f} cm off the row after 5 s"
    paper_last = _late_lateral_error(lag_aware=False)
    assert paper_last > max(5 * last, 0.02), "the paper's model should not settle this lag"


def test_the_sensed_controller_configures_the_lags_it_is_told() -> None:
    estimator = EstimatorConfig(lags=Lags(0.2, 0.3, 0.4))
    nmpc = NmpcConfig()
    lags = {m: SensingConfig(estimator, nmpc_lags=m).nmpc_config(nmpc).lags for m in NMPC_LAGS}
    assert lags == {
        "auto": (0.2, 0.3, 0.0),  # the path formulation: no speed feedforward, steering lags
        "all": (0.2, 0.3, 0.4),
        "steering": (0.2, 0.3, 0.0),
        "none": (0.0, 0.0, 0.0),
    }
    time = NmpcConfig(reference="time")
    auto = SensingConfig(estimator).nmpc_config(time)  # with the speed feedforward: all lags
    assert auto.speed_feedforward and auto.lags == (0.2, 0.3, 0.4)
    plain = SensingConfig(estimator, speed_feedforward=False).nmpc_config(time)
    assert not plain.speed_feedforward and plain.lags == (0.2, 0.3, 0.0)


def test_bad_lags_and_servo_states_are_refused() -> None:
    for lags in [(0.2, 0.2), (-0.1, 0.0, 0.0), (math.nan, 0.0, 0.0), (0.0, 0.0, 9.0)]:
        with pytest.raises(ValueError, match=r"NmpcConfig\.lags"):
            NmpcConfig(lags=lags)  # type: ignore[arg-type]
    nmpc = NmpcConfig(solver="fast", N=10, reference="time", lags=(0.2, 0.2, 0.3))
    reference = scenario_reference("paper-field", nmpc.Ts)
    guidance = Guidance(nmpc, reference, FastSolver(nmpc, FastOptions(jit=False)))
    with pytest.raises(ValueError, match="servos"):
        guidance.step(reference.states()[0], 0, servos=np.array([0.0, math.inf, 0.0]))
    with pytest.raises(ValueError, match="nmpc_lags"):
        SensingConfig(nmpc_lags="speed")
    cmd = guidance.step(reference.states()[0], 0)  # without: the servos settled
    assert cmd.solve_ok and cmd.x_plan.shape == (nmpc.N + 1, 6)
    assert np.all(np.isfinite(cmd.u))
