"""Guidance edges the (partial) full mutation run of controller/guidance.py found untested, with
the real baseline solver of test_guidance_path_units (N = 10)."""

from __future__ import annotations

import math

import pytest
from test_guidance_path_units import CFG, FIELD, StandingPlans, _plant

from controller.baseline import BaselineSolver
from controller.guidance import MODE_NMPC, MODE_STOP, Guidance


@pytest.fixture(scope="module")
def solver() -> BaselineSolver:
    return BaselineSolver(CFG)


@pytest.mark.parametrize(
    ("y", "heading_deg", "approach"),
    [(0.29, 0.0, False), (0.31, 0.0, True), (0.0, 9.5, False), (0.0, 10.5, True)],
)
def test_a_start_within_0_3_m_and_10_deg_of_the_path_start_needs_no_approach(
    solver: BaselineSolver, y: float, heading_deg: float, approach: bool
) -> None:
    g = Guidance(CFG, FIELD, solver)
    g.step(_plant(y=y, theta=math.radians(heading_deg)), 0)
    assert (g.approach_m > 0.0) is approach


def test_the_stall_stop_comes_after_10_s_of_standing_not_sooner(solver: BaselineSolver) -> None:
    """docs: 10 s at under 5 cm/s with under 0.5 m of progress is a stall (CFG.Ts = 0.1 s)."""
    assert CFG.Ts == 0.1
    g = Guidance(CFG, FIELD.states(), StandingPlans(solver, 0.0))
    modes = [g.step(_plant(x=1.0), k).mode for k in range(100)]
    assert set(modes) == {MODE_NMPC}  # 9.9 s of standing: not yet
    assert g.step(_plant(x=1.0), 100).mode == MODE_STOP


def test_a_guidance_command_is_frozen(solver: BaselineSolver) -> None:
    cmd = Guidance(CFG, FIELD, solver).step(_plant(), 0)
    with pytest.raises(AttributeError):
        cmd.mode = MODE_STOP  # type: ignore[misc]
