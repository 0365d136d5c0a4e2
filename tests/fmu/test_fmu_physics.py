"""Physics of the plant through FmuPlant: no-slip constraints, accuracy, the paper's reductions,
joint saturation, actuator lags, arbitrary communication steps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmu_reference import integrate, random_segments
from scipy.integrate import solve_ivp

from sil.fmu_plant import FmuPlant

DEG = math.pi / 180


def run(plant: FmuPlant, segments: list, substeps: int = 1) -> list[dict[str, float]]:
    """Applies each (duration, u); returns the outputs after every (sub)step, starting at t0."""
    rows = [plant.outputs()]
    for duration, u in segments:
        plant.set_inputs(*u)
        for _ in range(substeps):
            plant.do_step(duration / substeps)
            rows.append(plant.outputs())
    return rows


def lateral_speed(
    rows: list[dict[str, float]], x: str, y: str, heading: np.ndarray, dt: float
) -> np.ndarray:
    """Velocity of point (x, y) normal to heading, by central differences of the outputs."""
    px = np.array([r[x] for r in rows])
    py = np.array([r[y] for r in rows])
    vx, vy = (px[2:] - px[:-2]) / (2 * dt), (py[2:] - py[:-2]) / (2 * dt)
    h = heading[1:-1]
    return -vx * np.sin(h) + vy * np.cos(h)


def test_no_slip_constraints_hold_on_the_outputs() -> None:
    rng = np.random.default_rng(7)
    dt = 0.002
    with FmuPlant(params={"beta_max": 3.1}) as plant:  # the random reversing jackknifes
        # inputs change every 0.5 s; differences are taken away from the switching instants
        rows = run(plant, random_segments(rng, 24, 0.5), substeps=250)
    out = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    phi_front = out["theta_f"] + out["phi"]
    speeds = {
        "trailer axle": lateral_speed(rows, "x_t", "y_t", out["theta_t"], dt),
        "rear axle": lateral_speed(rows, "x_r", "y_r", out["theta_r"], dt),
        "front axle": lateral_speed(rows, "x_f", "y_f", phi_front, dt),
    }
    keep = np.array([(i % 250) not in (0, 1, 249) for i in range(1, len(rows) - 1)])
    for where, v in speeds.items():
        assert np.max(np.abs(v[keep])) < 1e-5, where
    # and the points really move: the check is not vacuous
    vx = np.diff(out["x_f"]) / dt
    assert np.max(np.abs(vx)) > 0.5


def test_60_s_random_run_matches_tight_reference_below_1e_minus_6_m() -> None:
    rng = np.random.default_rng(1)
    segments = random_segments(rng, 600, 0.1)  # NMPC-like: |omega| <= 15 deg/s, |v| <= 2 m/s
    reference = np.array(integrate(np.zeros(6), segments))
    assert np.max(np.abs(reference[:, [3, 5]])) < 60 * DEG  # the reference has no joint limits
    with FmuPlant() as plant:
        rows = run(plant, segments)[1:]
    states = np.array(
        [[r[n] for n in ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")] for r in rows]
    )
    position_error = np.hypot(*(states[:, :2] - reference[:, :2]).T)
    assert position_error.max() < 1e-6
    assert np.abs(states[:, 2:] - reference[:, 2:]).max() < 1e-6


def test_any_communication_step_gives_the_same_trajectory() -> None:
    u = (1.7, 0.12, -0.08)
    finals = []
    for dt, n in [(0.1, 30), (0.037, 81), (1.0, 3), (3.0, 1)]:
        with FmuPlant() as plant:
            plant.set_inputs(*u)
            for _ in range(n):
                plant.do_step(dt)
            assert plant.time == pytest.approx(dt * n)
            finals.append((plant.time, plant.state()))
    reference = integrate(np.zeros(6), [(3.0, u)])[-1]
    for t, state in finals[:1] + finals[2:]:
        np.testing.assert_allclose(state, reference, atol=1e-7, err_msg=f"t={t}")
    t, state = finals[1]  # 81 * 0.037 = 2.997 s
    np.testing.assert_allclose(state, integrate(np.zeros(6), [(t, u)])[-1], atol=1e-7)


def lavalle_car_with_trailer(
    L: float, d: float, v_f: float, phi_of_t, t_end: float, x0: np.ndarray
) -> np.ndarray:
    """LaValle (2006) 13.1.2.4: car (rear axle x, y, heading theta, wheelbase L) pulling one
    trailer hitched at the rear axle, hitch-to-axle d. Speed s of the rear axle."""

    def f(t: float, q: np.ndarray) -> np.ndarray:
        _, _, theta, theta1 = q
        phi = phi_of_t(t)
        s = v_f * math.cos(phi)  # the front axle moves at v_f along theta + phi
        return np.array(
            [
                s * math.cos(theta),
                s * math.sin(theta),
                s / L * math.tan(phi),
                s / d * math.sin(theta - theta1),
            ]
        )

    return solve_ivp(f, (0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]


def test_reduces_to_lavalle_car_with_trailer_for_gamma_0_and_d1_0() -> None:
    params = {"d1": 0.0}
    v_f, omega2 = 1.2, 0.1  # phi(t) = omega2 * t: steering ramps while gamma stays 0
    with FmuPlant(params=params, initial={"theta_r": 0.3, "beta": 0.2}) as plant:
        r0 = plant.outputs()
        plant.set_inputs(v_f, 0.0, omega2)
        for _ in range(80):
            plant.do_step(0.1)
        out = plant.outputs()
    x0 = np.array([r0["x_r"], r0["y_r"], r0["theta_r"], r0["theta_t"]])
    expected = lavalle_car_with_trailer(0.8 + 1.3, 1.3, v_f, lambda t: omega2 * t, 8.0, x0)
    assert out["gamma"] == 0.0
    np.testing.assert_allclose(
        [out["x_r"], out["y_r"], out["theta_r"], out["theta_t"]], expected, atol=1e-8
    )


def test_straight_line() -> None:
    heading = 0.7
    with FmuPlant(initial={"x_t": 2.0, "y_t": -1.0, "theta_r": heading}) as plant:
        plant.set_inputs(1.5, 0.0, 0.0)
        for _ in range(100):
            plant.do_step(0.1)
        out = plant.outputs()
    assert out["x_t"] == pytest.approx(2.0 + 15.0 * math.cos(heading), abs=1e-12)
    assert out["y_t"] == pytest.approx(-1.0 + 15.0 * math.sin(heading), abs=1e-12)
    assert out["beta"] == out["gamma"] == out["phi"] == 0.0
    assert out["theta_r"] == out["theta_t"] == heading


def test_a_side_slope_slides_the_whole_vehicle_only_while_it_moves() -> None:
    heading, drift = 0.7, (0.02, -0.05)
    params = {"drift_x": drift[0], "drift_y": drift[1]}
    with FmuPlant(params=params, initial={"theta_r": heading}) as plant:
        for _ in range(10):
            plant.do_step(0.1)  # parked: no slide
        assert plant.outputs()["x_t"] == plant.outputs()["y_t"] == 0.0
        plant.set_inputs(1.5, 0.0, 0.0)
        for _ in range(100):
            plant.do_step(0.1)
        out = plant.outputs()
    assert out["x_t"] == pytest.approx(15.0 * math.cos(heading) + 10 * drift[0], abs=1e-9)
    assert out["y_t"] == pytest.approx(15.0 * math.sin(heading) + 10 * drift[1], abs=1e-9)
    assert out["x_f"] - out["x_t"] == pytest.approx(3.9 * math.cos(heading), abs=1e-9)  # rigid
    assert out["beta"] == out["gamma"] == 0.0 and out["theta_r"] == heading


def instantaneous_centre(out: dict[str, float]) -> np.ndarray:
    """Intersection of the rear axle line and the front wheel axis (the no-slip ICR)."""
    pr = np.array([out["x_r"], out["y_r"]])
    pf = np.array([out["x_f"], out["y_f"]])
    nr = np.array([-math.sin(out["theta_r"]), math.cos(out["theta_r"])])
    wheel = out["theta_f"] + out["phi"]
    nf = np.array([-math.sin(wheel), math.cos(wheel)])
    a, _ = np.linalg.solve(np.column_stack([nr, -nf]), pf - pr)
    return pr + a * nr


@pytest.mark.parametrize(
    ("gamma0", "phi0"), [(20 * DEG, 0.0), (0.0, 25 * DEG), (-30 * DEG, 15 * DEG)]
)
def test_steady_turn_radius(gamma0: float, phi0: float) -> None:
    """Fixed joints: every axle circles the ICR; the trailer settles on R_t^2 = R_h^2 - d2^2."""
    v_f = 1.0
    with FmuPlant(initial={"gamma": gamma0, "phi": phi0}) as plant:
        plant.set_inputs(v_f, 0.0, 0.0)
        centre = instantaneous_centre(plant.outputs())
        rows = run(plant, [(120.0, (v_f, 0.0, 0.0))], substeps=1200)
    radius = {
        p: np.hypot(
            np.array([r[f"x_{p}"] for r in rows]) - centre[0],
            np.array([r[f"y_{p}"] for r in rows]) - centre[1],
        )
        for p in "rfht"
    }
    for p in "rf":  # rigid tractor: fixed radii from the start
        assert np.ptp(radius[p]) < 1e-8, p
    # the geometric prediction of the rear radius from the model's own rates
    theta_r_dot = v_f * math.sin(gamma0 + phi0) / (1.3 + 0.8 * math.cos(gamma0))
    v_r = v_f * math.cos(gamma0 + phi0) + 0.8 * math.sin(gamma0) * theta_r_dot
    assert radius["r"][0] == pytest.approx(abs(v_r / theta_r_dot), rel=1e-9)
    assert radius["h"][-1] == pytest.approx(math.hypot(radius["r"][0], 0.5), rel=1e-9)
    assert radius["t"][-1] == pytest.approx(math.sqrt(radius["h"][-1] ** 2 - 1.3**2), rel=1e-6)


def test_joints_saturate_at_their_limits() -> None:
    with FmuPlant(params={"gamma_max": 40 * DEG, "phi_max": 30 * DEG}) as plant:
        plant.set_inputs(1.0, 0.3, -0.3)
        for _ in range(50):
            plant.do_step(0.1)
        out = plant.outputs()
        assert out["gamma"] == pytest.approx(40 * DEG, abs=1e-15)
        assert out["phi"] == pytest.approx(-30 * DEG, abs=1e-15)
        plant.set_inputs(1.0, -0.1, 0.1)  # leaving the limit is immediate (no wind-up)
        plant.do_step(1.0)
        assert plant.outputs()["gamma"] == pytest.approx(40 * DEG - 0.1, abs=1e-12)
        assert plant.outputs()["phi"] == pytest.approx(-30 * DEG + 0.1, abs=1e-12)


def test_lags_are_first_order() -> None:
    tau_g, tau_p, tau_v, omega, v = 0.4, 0.25, 0.8, 0.1, 1.5
    params = {"tau_gamma": tau_g, "tau_phi": tau_p, "tau_v": tau_v}
    with FmuPlant(params=params) as plant:
        plant.set_inputs(v, omega, -omega)
        for _ in range(20):
            plant.do_step(0.1)
        out = plant.outputs()
        gamma_cmd, phi_cmd = plant.get(["gamma_cmd", "phi_cmd"])
    t = 2.0
    # servo: angle' = (angle_cmd - angle)/tau with angle_cmd = omega t -> ramp lagging by tau
    assert gamma_cmd == pytest.approx(omega * t, abs=1e-12)
    assert phi_cmd == pytest.approx(-omega * t, abs=1e-12)
    assert out["gamma"] == pytest.approx(omega * (t - tau_g * (1 - math.exp(-t / tau_g))), abs=1e-9)
    assert out["phi"] == pytest.approx(-omega * (t - tau_p * (1 - math.exp(-t / tau_p))), abs=1e-9)
    assert out["v_act"] == pytest.approx(v * (1 - math.exp(-t / tau_v)), abs=1e-8)


def test_lags_off_by_default_the_plant_follows_the_commands_exactly() -> None:
    with FmuPlant() as plant:
        plant.set_inputs(1.5, 0.1, -0.1)
        plant.do_step(2.0)
        out = plant.outputs()
    assert out["gamma"] == pytest.approx(0.2, abs=1e-14)
    assert out["phi"] == pytest.approx(-0.2, abs=1e-14)
    assert out["v_act"] == 1.5
