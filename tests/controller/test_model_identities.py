"""The CasADi model: kinematic identities, the tractor-only variant, and agreement with the FMU."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from controller.model import (
    NU,
    NX,
    VehicleParams,
    controller_to_plant,
    dynamics,
    front_axle,
    geometry,
    plant_to_controller,
    tractor_dynamics,
    trailer_from_front,
)
from sil.fmu_plant import FmuPlant

P = VehicleParams()
RNG = np.random.default_rng(3)


def random_states(n: int) -> np.ndarray:
    x = np.zeros((n, NX))
    x[:, 0:2] = RNG.uniform(-20, 20, (n, 2))
    x[:, 2] = RNG.uniform(-np.pi, np.pi, n)
    x[:, 3:6] = RNG.uniform(-0.5, 0.5, (n, 3))
    return x


def random_inputs(n: int) -> np.ndarray:
    return np.column_stack(
        [RNG.uniform(-2, 2, n), RNG.uniform(-0.26, 0.26, n), RNG.uniform(-0.26, 0.26, n)]
    )


def _velocity(point: ca.Function, f: ca.Function) -> ca.Function:
    """d/dt of a body point along the model's trajectories: J(x) f(x, u)."""
    x, u = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    return ca.Function("v", [x, u], [ca.jacobian(point(x), x) @ f(x, u)])


def _e(theta: float) -> np.ndarray:
    return np.array([np.cos(theta), np.sin(theta)])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def test_no_lateral_slip_at_any_axle() -> None:
    f, geo = dynamics(P), geometry(P)
    x_sym = ca.SX.sym("x", NX)
    points = geo(x_sym)
    names = geo.name_out()
    point_fns = {n: ca.Function(n, [x_sym], [p]) for n, p in zip(names, points, strict=True)}
    vel = {n: _velocity(point_fns[n], f) for n in ("trailer", "rear", "front")}
    for x, u in zip(random_states(50), random_inputs(50), strict=True):
        theta_r, gamma, beta, phi = x[2], x[3], x[4], x[5]
        v_front = np.asarray(vel["front"](x, u)).ravel()
        np.testing.assert_allclose(v_front, u[0] * _e(theta_r + gamma + phi), atol=1e-12)
        assert abs(_cross(_e(theta_r), np.asarray(vel["rear"](x, u)).ravel())) < 1e-12
        assert abs(_cross(_e(theta_r - beta), np.asarray(vel["trailer"](x, u)).ravel())) < 1e-12


def test_tractor_variant_is_the_front_axle_of_the_trailer_model() -> None:
    f, g = dynamics(P), tractor_dynamics(P)
    v_front = _velocity(front_axle(P), f)
    for x, u in zip(random_states(50), random_inputs(50), strict=True):
        z = plant_to_controller(P, "tractor", x)
        zdot = np.asarray(g(z, u)).ravel()
        xdot = np.asarray(f(x, u)).ravel()
        np.testing.assert_allclose(zdot[0:2], np.asarray(v_front(x, u)).ravel(), atol=1e-12)
        np.testing.assert_allclose(zdot[2:], xdot[2:], atol=1e-12)


def test_state_maps_round_trip() -> None:
    for x in random_states(20):
        z = plant_to_controller(P, "tractor", x)
        np.testing.assert_allclose(z[0:2], np.asarray(front_axle(P)(x)).ravel(), atol=1e-12)
        np.testing.assert_allclose(controller_to_plant(P, "tractor", z), x, atol=1e-12)
        np.testing.assert_allclose(np.asarray(trailer_from_front(P)(z)).ravel(), x[0:2], atol=1e-12)
        np.testing.assert_array_equal(plant_to_controller(P, "trailer", x), x)


def test_straight_vehicle_length() -> None:
    x = np.zeros(NX)
    np.testing.assert_allclose(np.asarray(front_axle(P)(x)).ravel(), [P.length, 0.0])


def test_unknown_model_is_rejected() -> None:
    with pytest.raises(ValueError, match="controller model"):
        plant_to_controller(P, "bicycle", np.zeros(NX))


@pytest.fixture(scope="module")
def plant() -> FmuPlant:
    with FmuPlant() as p:
        yield p


def _reset(plant: FmuPlant, x: np.ndarray) -> None:
    names = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
    plant.reset(initial=dict(zip(names, map(float, x), strict=True)))


def test_same_derivatives_as_the_fmu(plant: FmuPlant) -> None:
    """Central difference of FMU steps of ±h (two runs) vs f(x, u)."""
    f, h = dynamics(P), 1e-4
    for x, u in zip(random_states(15), random_inputs(15), strict=True):
        _reset(plant, x)
        plant.set_inputs(*u)
        plant.do_step(h)
        forward = plant.state()
        _reset(plant, x)
        plant.set_inputs(*(-u))
        plant.do_step(h)
        backward_flipped = plant.state()  # the -u run mirrors time for this kinematic model
        derivative = (forward - backward_flipped) / (2 * h)
        np.testing.assert_allclose(derivative, np.asarray(f(x, u)).ravel(), atol=1e-6)


def test_same_one_step_result_as_the_fmu(plant: FmuPlant) -> None:
    f = dynamics(P)
    xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    step = ca.integrator(
        "step",
        "cvodes",
        {"x": xs, "p": us, "ode": f(xs, us)},
        0.0,
        0.1,
        {"abstol": 1e-12, "reltol": 1e-12},
    )
    for x, u in zip(random_states(15), random_inputs(15), strict=True):
        _reset(plant, x)
        plant.set_inputs(*u)
        plant.do_step(0.1)
        expected = np.asarray(step(x0=x, p=u)["xf"]).ravel()
        np.testing.assert_allclose(plant.state(), expected, atol=1e-8)
        out = plant.outputs()
        np.testing.assert_allclose(
            [out["x_f"], out["y_f"]], np.asarray(front_axle(P)(expected)).ravel(), atol=1e-8
        )
