"""Every rejection path of the NMPC options and obstacles."""

from __future__ import annotations

import math

import pytest

from controller.config import NmpcConfig
from controller.model import VehicleParams
from controller.obstacles import Ellipse


def test_paper_defaults() -> None:
    c = NmpcConfig()
    assert (c.Ts, c.N, c.model, c.solver) == (0.1, 60, "trailer", "baseline")
    assert c.reference == "path"  # the paper's "time" is stated by the built-in paper-field
    assert c.Q == c.P == (150.0, 300.0, 1.0, 100.0, 1.0, 100.0) and c.R == (25.0, 1.0, 1.0)
    assert math.isclose(math.degrees(c.gamma_max), 60) and math.isclose(c.v_max, 2.0)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"model": "bicycle"}, "model must be one of"),
        ({"solver": "acados"}, "solver must be one of"),
        ({"Ts": 0.0}, "Ts must be > 0"),
        ({"Ts": float("nan")}, "Ts must be a finite"),
        ({"Ts": True}, "Ts must be a finite"),
        ({"N": 0}, "N must be an integer"),
        ({"N": 10.0}, "N must be an integer"),
        ({"N": 501}, "N must be an integer"),
        ({"Q": (1.0,) * 5}, "Q needs 6"),
        ({"P": (1.0, 1, 1, 1, 1, -1)}, "P weights"),
        ({"R": (1.0, float("inf"), 1.0)}, "R weights"),
        ({"v_max": -1.0}, "v_max must be > 0"),
        ({"omega_max": 0.0}, "omega_max"),
        ({"dv_max": float("nan")}, "dv_max"),
        ({"domega_max": "fast"}, "domega_max"),
        ({"gamma_max": math.pi / 2}, "gamma_max must be < pi/2"),
        ({"phi_max": -0.1}, "phi_max must be > 0"),
        ({"max_failures": 0}, "max_failures must be an integer >= 1"),
        ({"max_failures": 60}, "max_failures must be < N"),
        ({"obstacles": [Ellipse(0, 0, 1, 1)]}, "tuple of Ellipse"),
        ({"obstacles": ((0, 0, 1, 1),)}, "tuple of Ellipse"),
        ({"max_iter": 0}, "max_iter"),
        ({"vehicle": {"L_f": 1}}, "VehicleParams"),
        ({"speed": 3}, "unknown option"),
    ],
)
def test_bad_options_are_rejected(changes: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        NmpcConfig().updated(**changes)


@pytest.mark.parametrize(
    "kwargs",
    [{"L_f": float("nan")}, {"d2": 0.0}, {"L_r": -1.0}, {"d1": -0.1}, {"L_f": "x"}],
)
def test_bad_vehicle_params_are_rejected(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        VehicleParams(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"a": 0.0}, "semi-axes"),
        ({"b": -1.0}, "semi-axes"),
        ({"cx": float("nan")}, "finite"),
        ({"angle": None}, "number"),
        ({"bodies": ()}, "bodies"),
        ({"bodies": ("hitch",)}, "bodies"),
    ],
)
def test_bad_ellipses_are_rejected(kwargs: dict, message: str) -> None:
    base = {"cx": 1.0, "cy": 2.0, "a": 1.0, "b": 0.5}
    with pytest.raises(ValueError, match=message):
        Ellipse(**{**base, **kwargs})


def test_ellipse_level() -> None:
    e = Ellipse(10.0, 0.0, 2.0, 1.0, angle=math.pi / 2)
    assert e.contains(10.0, 1.9) and not e.contains(11.5, 0.0)
