"""The tractor ECU's receiver rules, driven with sim time."""

from __future__ import annotations

import pytest

from gateway.ecu_rules import EcuRules, EcuRulesConfig
from gateway.frames import ArticulatedCmd, Rejected

TS = 0.05


class Stream:
    """Frames with consecutive alive counters, as a well-behaved gateway sends them."""

    def __init__(self, rules: EcuRules, t: float = 0.0) -> None:
        self.rules, self.t, self.counter = rules, t, 0

    def send(
        self, mode: str, u: tuple[float, float, float] = (0.0, 0.0, 0.0), **kw: object
    ) -> None:
        session = self.rules.session_token
        frame = ArticulatedCmd(mode, *u, counter=self.counter % 16, session=session, **kw)  # type: ignore[arg-type]
        self.rules.on_frame(self.t, frame)
        self.counter += 1
        self.t += TS

    def engage(self, u: tuple[float, float, float] = (1.5, 0.1, -0.1)) -> None:
        for mode in ("off", "armed", "engaged"):
            self.send(mode, u if mode == "engaged" else (0.0, 0.0, 0.0))


def test_starts_off_and_engages_only_after_off_armed_engaged() -> None:
    rules = EcuRules()
    s = Stream(rules)
    assert rules.update(0.0).state == "off"
    s.send("engaged", (1.0, 0.1, 0.1))
    assert rules.state == "off" and rules.exit_code == "sequence_error"
    s.send("armed")  # armed without a preceding off
    assert rules.state == "off"
    s.engage((1.0, 0.1, 0.2))
    out = rules.update(s.t)
    assert out.engaged and (out.v_f, out.omega1, out.omega2) == (1.0, 0.1, 0.2)
    assert out.exit_code == "none"


def test_armed_inputs_are_not_applied() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.send("off")
    s.send("armed", (1.0, 0.2, 0.2))
    out = rules.update(s.t)
    assert out.state == "armed" and (out.v_f, out.omega1, out.omega2) == (0.0, 0.0, 0.0)


def test_min_armed_dwell_is_enforced() -> None:
    rules = EcuRules(EcuRulesConfig(min_armed_s=0.1))
    s = Stream(rules)
    s.engage()
    assert rules.state == "armed"  # engaged came 50 ms after armed
    s.send("engaged", (1.0, 0.0, 0.0))
    s.send("engaged", (1.0, 0.0, 0.0))
    assert rules.state == "engaged"


@pytest.mark.parametrize(
    ("fault", "exit_code"),
    [
        (Rejected(0x0CFF101C, "bad_crc", "x"), "bad_crc"),
        (Rejected(0x0CFF101C, "out_of_range", "x"), "out_of_range"),
        (Rejected(0x0CFF101C, "bad_frame", "x"), "bad_frame"),
        ("repeat", "counter_repeated"),
        ("jump", "counter_jump"),
    ],
)
def test_faults_disengage_and_need_off_before_reengaging(fault: object, exit_code: str) -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage()
    if fault == "repeat":
        s.counter -= 1
        s.send("engaged", (1.5, 0.1, -0.1))
    elif fault == "jump":
        s.counter += 5
        s.send("engaged", (1.5, 0.1, -0.1))
    else:
        rules.on_frame(s.t, fault)  # type: ignore[arg-type]
    out = rules.update(s.t)
    assert out.state == "fault" and out.exit_code == exit_code
    assert (out.omega1, out.omega2) == (0.0, 0.0)
    applied = rules.counts.applied
    for _ in range(3):
        s.send("engaged", (1.5, 0.1, -0.1))  # the gateway did not notice: still nothing applied
    s.send("armed")
    assert rules.state == "fault" and rules.counts.applied == applied
    s.engage()  # off leaves fault, but the fault is not acknowledged: no engage, code kept
    assert rules.state == "off" and rules.exit_code == exit_code
    assert rules.acknowledge(s.t)  # the operator at the ECU
    s.engage()
    assert rules.state == "engaged" and rules.exit_code == "none"


def test_one_lost_frame_is_tolerated_two_are_a_jump() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage()
    s.counter += 1  # one frame lost
    s.send("engaged", (1.0, 0.0, 0.0))
    assert rules.state == "engaged"
    s.counter += 2
    s.send("engaged", (1.0, 0.0, 0.0))
    assert rules.exit_code == "counter_jump"


def test_timeout_disengages_after_200_ms_and_ramps_v_f_at_5_m_s2() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage((2.0, 0.1, 0.1))
    last_rx = s.t - TS
    assert rules.update(last_rx + 0.2).engaged  # exactly 200 ms: still fine
    out = rules.update(last_rx + 0.25)
    assert out.state == "fault" and out.exit_code == "can_timeout"
    assert (out.omega1, out.omega2) == (0.0, 0.0)
    assert out.v_f == pytest.approx(2.0 - 5.0 * 0.05)
    speeds = [rules.update(last_rx + 0.25 + 0.1 * k).v_f for k in range(1, 6)]
    assert speeds == pytest.approx([1.25, 0.75, 0.25, 0.0, 0.0])


def test_off_with_a_stop_reason_reports_remote_command_timeout() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage()
    s.send("off", stop_reason="controller_lost")
    assert rules.state == "off" and rules.exit_code == "remote_command_timeout"
    s.engage()
    s.send("off")
    assert rules.exit_code == "commanded_off"


def test_foreign_rejections_are_ignored() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage()
    rules.on_frame(s.t, Rejected(0x123, "foreign", "unknown ID"))
    assert rules.state == "engaged" and rules.counts.rejected == 0
