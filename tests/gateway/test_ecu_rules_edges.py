"""The ECU's receiver rules where mutation testing found them unguarded: the config's ranges,
the session token, every count, a bus lost in any state, a token that is equal but not the same
object, and the SIL operator's acknowledge delay."""

from __future__ import annotations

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


@pytest.mark.parametrize("token", [0, -1, 2**32, True, 1.0, "7"])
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
