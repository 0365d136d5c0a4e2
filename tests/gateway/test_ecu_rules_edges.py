"""The ECU's receiver rules where mutation testing found them unguarded: the config's ranges,
the session token, every count, a bus lost in any state, a token that is equal but not the same
object, and the SIL operator's acknowledge delay."""

from __future__ import annotations

import itertools
import math

import pytest

from gateway.ecu_rules import TOKEN_LIMIT, EcuCounts, EcuRules, EcuRulesConfig
from gateway.frames import ArticulatedCmd, Rejected

TS = 0.05


class Stream:
    """Consecutive alive counters, the session given per frame (default: the ECU's own)."""

    def __init__(self, rules: EcuRules, t: float = 0.0) -> None:
        self.rules, self.t, self.counter = rules, t, 0

    def send(self, mode: str, v_f: float = 0.0, session: int | None = None) -> None:
        token = self.rules.session_token if session is None else session
        frame = ArticulatedCmd(mode, v_f, 0.0, 0.0, counter=self.counter % 16, session=token)
        self.rules.on_frame(self.t, frame)
        self.counter += 1
        self.t += TS

    def engage(self, v_f: float = 1.5, session: int | None = None) -> None:
        for mode in ("off", "armed", "engaged"):
            self.send(mode, v_f if mode == "engaged" else 0.0, session)


@pytest.mark.parametrize("delay", [0.0, 0.5, 3.0])
def test_an_acknowledge_delay_of_zero_or_more_is_accepted(delay: float) -> None:
    assert EcuRulesConfig(auto_acknowledge_s=delay).auto_acknowledge_s == delay


@pytest.mark.parametrize("delay", [-0.1, -math.inf, math.nan])
def test_a_negative_or_nan_acknowledge_delay_is_refused(delay: float) -> None:
    with pytest.raises(ValueError, match="auto_acknowledge_s"):
        EcuRulesConfig(auto_acknowledge_s=delay)


@pytest.mark.parametrize("token", [1, 0x5EED1234, TOKEN_LIMIT - 1])
def test_tokens_1_to_2_32_minus_1_are_accepted_and_used(token: int) -> None:
    assert TOKEN_LIMIT == 2**32
    assert EcuRules(EcuRulesConfig(session_token=token)).session_token == token


@pytest.mark.parametrize("token", [0, -1, 2**32, 2**32 + 1, 2**40, True, 1.0, "7"])
def test_tokens_outside_1_to_2_32_minus_1_are_refused(token: object) -> None:
    with pytest.raises(ValueError, match="session_token"):
        EcuRulesConfig(session_token=token)  # type: ignore[arg-type]


def test_random_tokens_span_the_32_bit_range() -> None:
    tokens = [EcuRules().session_token for _ in range(64)]
    assert all(0 < t < 2**32 for t in tokens)
    assert max(tokens) > 2**24  # 64 draws all below 2^24: probability 2^-512


def test_counts_start_at_zero_and_count_each_event_once() -> None:
    assert EcuCounts() == EcuCounts(0, 0, 0, 0, 0, 0)
    rules = EcuRules()
    s = Stream(rules)
    s.engage()  # 3 accepted, 1 applied, 1 engagement
    s.send("engaged", 1.5)  # 1 accepted, 1 applied
    rules.on_frame(s.t, Rejected(0x0CFF1001, "bad_crc", "crc"))  # 1 rejected, 1 fault
    s.send("off")  # 1 accepted
    assert rules.acknowledge(s.t)  # 1 acknowledged
    assert rules.counts == EcuCounts(
        accepted=5, rejected=1, applied=2, faults=1, engagements=1, acknowledged=1
    )


@pytest.mark.parametrize("state", ["off", "armed", "engaged"])
def test_a_lost_bus_is_a_can_timeout_fault_in_every_state(state: str) -> None:
    rules = EcuRules()
    s = Stream(rules)
    for mode in {"off": [], "armed": ["off", "armed"], "engaged": ["off", "armed", "engaged"]}[
        state
    ]:
        s.send(mode, 1.0 if mode == "engaged" else 0.0)
    assert rules.state == state
    rules.bus_lost(s.t)
    assert (rules.state, rules.exit_code, rules.counts.faults) == ("fault", "can_timeout", 1)
    rules.bus_lost(s.t + TS)  # already in fault: not a second fault
    assert rules.counts.faults == 1


def test_a_session_token_equal_in_value_but_another_object_is_accepted() -> None:
    """Tokens decoded from a frame are new int objects: compared by value, not identity."""
    rules = EcuRules(EcuRulesConfig(session_token=0x5EED1234))
    same_value = int(str(0x5EED1234))
    Stream(rules).engage(session=same_value)
    assert rules.state == "engaged" and rules.counts.rejected == 0


def test_the_operator_model_acknowledges_exactly_after_its_delay() -> None:
    rules = EcuRules(EcuRulesConfig(auto_acknowledge_s=0.5))
    s = Stream(rules)
    s.engage()
    fault_t = s.t
    rules.on_frame(fault_t, Rejected(0x0CFF1001, "bad_crc", "crc"))
    s.t += TS
    while s.t < fault_t + 0.5 - 1e-9:  # off frames until just before the delay: still pending
        s.send("off")
        assert rules.fault_pending and rules.exit_code == "bad_crc", s.t
    s.send("off")  # at fault + 0.5 s
    assert not rules.fault_pending and rules.exit_code == "none"
    assert rules.counts.acknowledged == 1


def test_an_engage_sequence_of_another_session_is_refused_as_bad_crc() -> None:
    """The codec folds the token into the CRC; a frame built by hand is refused here too."""
    rules = EcuRules(EcuRulesConfig(session_token=0x5EED1234))
    s = Stream(rules)
    s.send("off", session=0x1234)  # off needs no session
    s.send("armed", session=0x1234)
    assert (rules.state, rules.exit_code, rules.counts.rejected) == ("fault", "bad_crc", 1)


def _reengaged(v_f: float) -> tuple[EcuRules, Stream]:
    """Engaged at v_f, disengaged and at rest, acknowledged, engaged again: ramping from 0."""
    rules = EcuRules()
    s = Stream(rules)
    s.engage(v_f)
    rules.update(s.t)
    s.send("off")
    for _ in range(20):  # 1 s at 5 m/s^2: at rest
        s.t += TS
        rules.update(s.t)
    s.engage(v_f)
    return rules, s


@pytest.mark.parametrize("v_f", [1.5, -1.5])
def test_after_a_re_engage_speed_rises_at_v_f_accel_either_way(v_f: float) -> None:
    rules, s = _reengaged(v_f)
    speeds = []
    for _ in range(4):
        speeds.append(rules.update(s.t).v_f)
        s.send("engaged", v_f)
    step = math.copysign(EcuRulesConfig().v_f_accel * TS, v_f)  # one frame period per update
    assert 0 < speeds[0] / v_f < 0.25
    assert [b - a for a, b in itertools.pairwise(speeds)] == pytest.approx([step] * 3, abs=1e-9)


@pytest.mark.parametrize("lower", [0.0, 0.05])  # a stop; a smaller speed of the same sign
def test_a_falling_command_while_ramping_is_followed_at_once_and_ends_the_ramp(
    lower: float,
) -> None:
    rules, s = _reengaged(1.5)
    rules.update(s.t)
    s.send("engaged", 1.5)
    assert 0.1 < rules.update(s.t).v_f < 1.0  # still ramping, above the lower command
    s.send("engaged", lower)
    assert rules.update(s.t).v_f == lower  # no ramp down at the rise rate
    s.send("engaged", 1.2)
    assert rules.update(s.t).v_f == 1.2  # the ramp is over: a later rise is the command's own


def test_a_reversal_while_ramping_is_a_rise_from_the_applied_speed() -> None:
    """Ramping up past +0.3 m/s, commanded -0.3: smaller in size, but a change of sign, so
    rate-limited from the applied speed, never a jump to the command."""
    rules, s = _reengaged(1.0)
    before = rules.update(s.t).v_f
    while before < 0.4:
        s.send("engaged", 1.0)
        before = rules.update(s.t).v_f
    s.send("engaged", -0.3)
    after = rules.update(s.t).v_f
    assert after == pytest.approx(before - EcuRulesConfig().v_f_accel * TS)


def test_random_tokens_are_not_all_odd_or_all_even() -> None:
    tokens = [EcuRules().session_token for _ in range(64)]
    assert {t % 2 for t in tokens} == {0, 1}  # one parity in 64 draws: probability 2^-63


def test_the_config_and_the_output_are_frozen() -> None:
    config = EcuRulesConfig()
    with pytest.raises(AttributeError):
        config.timeout_s = 1.0  # type: ignore[misc]
    output = EcuRules(config).update(0.0)
    with pytest.raises(AttributeError):
        output.v_f = 1.0  # type: ignore[misc]


def test_random_tokens_reach_the_upper_half_of_the_range() -> None:
    tokens = [EcuRules().session_token for _ in range(64)]
    assert max(tokens) > 2**31  # all 64 in the lower half: probability 2^-64


def test_an_off_with_a_stop_reason_while_off_changes_no_exit_code() -> None:
    """Only a disengage (engaged, or armed) reports the gateway's stop reason."""
    rules = EcuRules()
    s = Stream(rules)
    for reason in ("command_timeout", "controller_lost"):
        frame = ArticulatedCmd("off", 0.0, 0.0, 0.0, reason, counter=s.counter % 16)
        rules.on_frame(s.t, frame)
        s.counter, s.t = s.counter + 1, s.t + TS
        assert (rules.state, rules.exit_code) == ("off", "none"), reason


def test_engaged_frames_inside_the_armed_dwell_are_not_applied() -> None:
    rules = EcuRules(EcuRulesConfig(min_armed_s=0.12))
    s = Stream(rules)
    s.engage(1.5)  # engaged 50 ms after armed: too early
    s.send("engaged", 1.5)  # 100 ms: still too early
    assert rules.state == "armed" and rules.counts.applied == 0
    assert rules.update(s.t).v_f == 0.0
    s.send("engaged", 1.5)
    assert rules.state == "engaged" and rules.counts.applied == 1


def test_a_re_engage_commanding_standstill_at_rest_stays_at_rest() -> None:
    rules, s = _reengaged(0.0)
    for _ in range(3):
        assert rules.update(s.t).v_f == 0.0
        s.send("engaged", 0.0)


def test_armed_as_the_very_first_frame_is_a_sequence_error() -> None:
    rules = EcuRules()
    Stream(rules).send("armed")
    assert (rules.state, rules.exit_code) == ("off", "sequence_error")


def test_engaged_frames_keep_the_exit_code_none_while_armed_early_and_while_engaged() -> None:
    rules = EcuRules(EcuRulesConfig(min_armed_s=0.12))
    s = Stream(rules)
    s.engage(1.0)  # engaged too early: still armed, nothing to report
    assert (rules.state, rules.exit_code) == ("armed", "none")
    s.send("engaged", 1.0)
    s.send("engaged", 1.0)
    s.send("engaged", 1.0)
    assert (rules.state, rules.exit_code) == ("engaged", "none")


def test_the_re_engage_ramp_is_1_m_s2_by_default_and_must_be_positive() -> None:
    rules, s = _reengaged(1.5)
    first = rules.update(s.t).v_f
    s.send("engaged", 1.5)
    assert rules.update(s.t).v_f - first == pytest.approx(1.0 * TS, abs=1e-9)  # 5 cm per 50 ms
    for bad in (-1.0, 0.0):
        with pytest.raises(ValueError):
            EcuRulesConfig(v_f_accel=bad)


def test_the_output_is_engaged_only_while_engaged() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.send("off")
    s.send("armed")
    assert rules.state == "armed" and not rules.update(s.t).engaged
    s.send("engaged", 1.0)
    assert rules.update(s.t).engaged


def test_an_armed_ecu_never_applies_the_speed_latched_while_engaged() -> None:
    """Engaged at 1.5 m/s, re-armed (a disengage), off, armed again: while armed the speed only
    decelerates at v_f_decel from what was applied, never back to the latched 1.5 m/s."""
    rules = EcuRules()
    s = Stream(rules)
    s.engage(1.5)
    assert rules.update(s.t).v_f == 1.5
    s.send("armed")  # re-arming is a disengage
    s.send("off")
    s.send("armed")
    assert rules.state == "armed"
    speeds = [rules.update(s.t + 0.05 * i).v_f for i in range(1, 4)]
    assert speeds[0] < 1.5 and speeds == sorted(speeds, reverse=True)


def test_the_first_update_after_power_up_has_no_time_to_ramp_in() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage(1.5)  # the first engage: applied at once, no update before it
    s.send("off")
    s.engage(1.5)  # a re-engage, still before any update
    assert rules.update(s.t).v_f == 0.0  # ramping from the applied 0, over no elapsed time


def test_a_refused_engaged_frame_is_not_counted_as_applied() -> None:
    rules = EcuRules()
    Stream(rules).send("engaged", 1.0)  # engaged straight from off: a sequence error
    assert (rules.exit_code, rules.counts.applied) == ("sequence_error", 0)
