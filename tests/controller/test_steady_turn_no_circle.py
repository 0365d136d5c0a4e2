"""A curve too tight for a steady circle (the hitch nearer the centre than d1) must not crash the
speed feedforward: the steady turn is clamped to the rear axle at the centre, continuously."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.model import VehicleParams
from controller.steady_turn import (
    front_speed_ratio,
    front_speed_reference,
    steady_hitch_angle,
    steady_turn,
)

LONG_HITCH = VehicleParams(d1=1.2, d2=0.6)  # d1 > d2: no steady circle below R = 1.039 m
BOUNDARY_KAPPA = 1.0 / math.sqrt(LONG_HITCH.d1**2 - LONG_HITCH.d2**2)


@pytest.mark.parametrize("kappa", [1.0, -1.0, 3.0])
def test_no_steady_circle_gives_finite_values(kappa: float) -> None:
    beta, gamma, phi, front = steady_turn(LONG_HITCH, kappa)
    assert all(math.isfinite(v) for v in (beta, gamma, phi, front))
    assert beta == pytest.approx(
        math.copysign(math.atan(LONG_HITCH.d2 * abs(kappa)) + math.pi / 2, kappa)
    )
    assert beta == steady_hitch_angle(LONG_HITCH.d1, LONG_HITCH.d2, kappa)
    assert math.copysign(1.0, gamma) == math.copysign(1.0, kappa) and gamma == phi
    assert 1.0 < front_speed_ratio(LONG_HITCH, kappa) < 10.0


def test_the_clamp_is_continuous_at_the_last_steady_circle() -> None:
    inside = steady_turn(LONG_HITCH, BOUNDARY_KAPPA * (1 - 1e-10))
    beyond = steady_turn(LONG_HITCH, BOUNDARY_KAPPA * (1 + 1e-10))
    assert np.allclose(inside, beyond, atol=1e-4)


def test_front_speed_reference_on_a_tight_circle() -> None:
    """A 1 m circle driven at 1 m/s, sampled at 0.1 s: the reference the guidance builds."""
    t = np.arange(0.0, 3.0, 0.1)
    states = np.column_stack([np.sin(t), 1 - np.cos(t), t])
    v_ref = front_speed_reference(states, 0.1, LONG_HITCH, "trailer")
    assert np.all(np.isfinite(v_ref)) and v_ref[-1] == 0.0
    assert np.all(v_ref[:-1] > 1.0)
