"""The ECU's alive-counter tolerance agrees with its timeout, at every cycle the gateway sends at.

Before: max_delta 2 at the 50 ms real-time cycle faulted the ECU on two lost frames in a row (a
150 ms gap its 200 ms timeout accepts), about once per 10^4 frames at the realistic profile's
1 % loss; one such fault cost a real-time run metres of along-track error."""

from __future__ import annotations

import math

import can
import pytest
from link_frames import CODEC, session_core

from gateway.core import CoreConfig
from gateway.e2e import CounterCheck, counter_tolerance
from gateway.ecu_rules import EcuRules, EcuRulesConfig
from gateway.frames import ArticulatedCmd, ArticulatedState

SESSION = 0x5EED


@pytest.mark.parametrize(
    ("timeout_s", "cycle_s", "steps"),
    [
        (0.2, 0.1, 2),  # lockstep: one lost frame
        (0.2, 0.05, 4),  # real time: three lost frames
        (0.2, 0.02, 10),
        (0.2, 0.2, 1),  # no frame may be lost
        (0.2, 0.0499, 4),
        (0.2, 0.0501, 3),
        (0.3, 0.1, 3),  # 0.3 / 0.1 is 2.9999999999999996 in floats: still 3
        (1.0, 0.02, 15),  # capped: a step of 16 looks like a repeated frame
        (0.32, 0.02, 15),  # exactly 16 steps: capped too
    ],
)
def test_the_tolerance_is_the_counter_steps_that_fit_in_the_timeout(
    timeout_s: float, cycle_s: float, steps: int
) -> None:
    assert counter_tolerance(timeout_s, cycle_s) == steps


@pytest.mark.parametrize(
    ("timeout_s", "cycle_s"),
    [(0.2, 0.0), (0.2, -0.05), (0.2, 0.3), (0.2, math.nan), (math.nan, 0.05), (math.inf, 0.05)],
)
def test_a_cycle_outside_0_to_the_timeout_or_not_finite_is_refused(
    timeout_s: float, cycle_s: float
) -> None:
    with pytest.raises(ValueError, match="counter_tolerance needs 0 < cycle_s <= timeout_s"):
        counter_tolerance(timeout_s, cycle_s)


def _engaged_then_lose(cycle_s: float, lost: int) -> EcuRules:
    """An ECU engaged by frames every cycle_s, then `lost` frames missing, then the next one."""
    config = EcuRulesConfig(
        session_token=SESSION, max_delta_counter=counter_tolerance(0.2, cycle_s)
    )
    rules = EcuRules(config)
    t, counter = 0.0, 0
    for mode in ("off", "armed", "engaged", "engaged"):
        rules.on_frame(t, ArticulatedCmd(mode, 1.0, 0, 0, counter=counter, session=SESSION))
        t, counter = t + cycle_s, counter + 1
    t, counter = t + lost * cycle_s, counter + lost
    rules.on_frame(t, ArticulatedCmd("engaged", 1.0, 0, 0, counter=counter % 16, session=SESSION))
    return rules


@pytest.mark.parametrize("cycle_s", [0.02, 0.05, 0.1])
def test_the_ecu_stays_engaged_exactly_while_the_gap_is_within_the_timeout(cycle_s: float) -> None:
    most = counter_tolerance(0.2, cycle_s) - 1  # lost frames the timeout accepts
    for lost in range(most + 1):
        rules = _engaged_then_lose(cycle_s, lost)
        assert rules.state == "engaged" and rules.counts.faults == 0, (cycle_s, lost)
    rules = _engaged_then_lose(cycle_s, most + 1)  # one more: the gap exceeds 200 ms
    assert rules.state == "fault" and rules.exit_code == "can_timeout"


def test_within_the_tolerance_a_larger_counter_step_still_faults() -> None:
    rules = EcuRules(EcuRulesConfig(session_token=SESSION, max_delta_counter=4))
    for counter, mode in enumerate(("off", "armed", "engaged")):
        rules.on_frame(
            0.05 * counter, ArticulatedCmd(mode, 1, 0, 0, counter=counter, session=SESSION)
        )
    rules.on_frame(0.15, ArticulatedCmd("engaged", 1, 0, 0, counter=2 + 5, session=SESSION))
    assert rules.state == "fault" and rules.exit_code == "counter_jump"  # 5 steps in 50 ms


def _state(counter: int) -> can.Message:
    return CODEC.encode(ArticulatedState("engaged", "none", 0.0, 0.0, 1.0, counter=counter)).message


@pytest.mark.parametrize(("timeout_s", "steps"), [(0.3, 3), (0.2, 2), (0.5, 5)])
def test_the_gateway_accepts_a_state_frame_after_the_losses_its_ecu_timeout_accepts(
    timeout_s: float, steps: int
) -> None:
    """ArticulatedState every 100 ms: with the DBC's 300 ms timeout a frame after two lost ones
    (a 300 ms gap) is the ECU still heard, not a counter jump; one step more is rejected."""
    for step in range(1, steps + 1):  # each step from a fresh reference: frame 0 again first
        core = session_core(CoreConfig(ecu_timeout_s=timeout_s))
        core.on_frame(0.0, _state(0))
        assert core.on_frame(0.1 * step, _state(step)) is not None, step
        assert core.counts.state_rejected == 0
    core = session_core(CoreConfig(ecu_timeout_s=timeout_s))
    core.on_frame(0.0, _state(0))
    assert core.on_frame(0.1 * steps, _state(steps + 1)) is None  # a jump within the gap
    assert core.counts.state_rejected == 1 and "counter jump" in core.last_error


@pytest.mark.parametrize("steps", [1, 15])
def test_a_counter_check_takes_steps_from_1_to_15(steps: int) -> None:
    check = CounterCheck(steps)
    assert check.check(0) == "first" and check.check(steps % 16) == "ok"
    assert check.check((steps + steps + 1) % 16) == ("jump" if steps < 15 else "repeated")


@pytest.mark.parametrize("steps", [0, 16, 17, -1])
def test_a_counter_check_beyond_1_to_15_is_refused(steps: int) -> None:
    with pytest.raises(ValueError, match=rf"^max_delta must be in 1\.\.15, got {steps}$"):
        CounterCheck(steps)
