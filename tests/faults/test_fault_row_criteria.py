"""The fault rows' pass criteria and helpers on their own, on constructed observations: every
criterion accepts the good outcome and refuses each single way it can go wrong (the integration
tests assert `row.passed`, which these functions compute)."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.ecu_rules import EcuOutput
from sil.faults import rows_inputs
from sil.faults.common import disengages, max_decel_per_step, stopped_at
from sil.faults.rows_inputs import (
    PAYLOAD_TYPES,
    BadPayload,
    bad_payloads,
    garbage_passed,
    persistent_passed,
    transient_passed,
    unexplained,
)
from sil.plant_node import StepRecord


def _record(t: float, v_f: float, state: str = "engaged", code: str = "none") -> StepRecord:
    applied = EcuOutput(v_f, 0.0, 0.0, state, code)
    return StepRecord(round(t / 0.1), t, np.zeros(6), {}, np.zeros(6), applied, True)


# -- zenoh-garbage ------------------------------------------------------------------------------
def test_every_bad_payload_fails_for_its_own_reason() -> None:
    payloads = bad_payloads()
    assert len({p.label for p in payloads}) == len(payloads)
    assert {p.target for p in payloads} == set(PAYLOAD_TYPES)
    for p in payloads:
        assert p.own_refusal(PAYLOAD_TYPES[p.target]) is None, p.label
    # Each reason is specific: no payload is refused for another payload's reason.
    for p in payloads:
        others = [q for q in payloads if q.reason != p.reason and q.reason in p.reason]
        assert not others, (p.label, [q.label for q in others])


def test_own_refusal_notices_a_mislabelled_payload() -> None:
    old_style = next(p for p in bad_payloads() if p.label == "state: x_t out of range")
    # The old row's "out of range" state used a key the contract does not know ("x"): it failed
    # as a missing field, which this check must call out.
    mislabelled = BadPayload(
        old_style.label, "plant_state", old_style.data.replace(b'"state"', b'"x"'), old_style.reason
    )
    assert mislabelled.own_refusal(PAYLOAD_TYPES["plant_state"]).startswith("refused for another")
    valid = BadPayload("ok", "plant_state", old_style.data.replace(b"1000000000.0", b"1.0"), "x")
    assert valid.own_refusal(PAYLOAD_TYPES["plant_state"]) == "accepted"


def test_unexplained_lists_payloads_whose_reason_was_never_logged() -> None:
    payloads = bad_payloads()
    logs = [f"gateway.bridge: rejected: field {p.reason} ..." for p in payloads]
    assert unexplained(payloads, logs) == []
    i = next(i for i, p in enumerate(payloads) if p.label == "state: x_t out of range")
    assert unexplained(payloads, logs[:i] + logs[i + 1 :]) == [payloads[i].label]
    assert unexplained(payloads, []) == [p.label for p in payloads]
    # Many log lines of one kind do not explain the others (the old "count >= sent" criterion).
    assert len(unexplained(payloads, [logs[0]] * 50)) >= len(payloads) - 2


GOOD_GARBAGE = {
    "sent": 12,
    "wrong_reason": {},
    "unexplained": [],
    "commands_missing": 0,
    "engaged_after": True,
    "run_exit": "completed",
}


@pytest.mark.parametrize(
    "change",
    [
        {"sent": 0},
        {"wrong_reason": {"cmd: v_f inf": "accepted"}},
        {"unexplained": ["state: phi missing"]},
        {"commands_missing": 1},
        {"engaged_after": False},
        {"run_exit": "remote_command_timeout"},
    ],
)
def test_garbage_criterion_refuses_each_failure(change: dict) -> None:
    assert garbage_passed(GOOD_GARBAGE)
    assert not garbage_passed(GOOD_GARBAGE | change)


# -- nmpc-failure -------------------------------------------------------------------------------
GOOD_TRANSIENT = {
    "modes": ["fallback", "fallback"],
    "disengages_before_persistent": 0,
    "all_published_finite": True,
}
GOOD_PERSISTENT = {
    "fallback_steps": 4,
    "stop_from_seq": rows_inputs.PERSISTENT_FROM + 4,
    "all_published_finite": True,
    "stopped_after_s": 1.2,
    "run_exit": "remote_command_timeout",
}


@pytest.mark.parametrize(
    "change",
    [
        {"modes": ["fallback", "track"]},
        {"modes": ["fallback", None]},
        {"modes": ["stop", "stop"]},
        {"disengages_before_persistent": 1},
        {"all_published_finite": False},
    ],
)
def test_transient_criterion_refuses_each_failure(change: dict) -> None:
    assert transient_passed(GOOD_TRANSIENT)
    assert not transient_passed(GOOD_TRANSIENT | change)


@pytest.mark.parametrize(
    "change",
    [
        {"fallback_steps": 3},
        {"fallback_steps": 5},
        {"stop_from_seq": rows_inputs.PERSISTENT_FROM + 5},
        {"stop_from_seq": None},
        {"all_published_finite": False},
        {"stopped_after_s": None},
        {"run_exit": "completed"},
    ],
)
def test_persistent_criterion_refuses_each_failure(change: dict) -> None:
    assert persistent_passed(GOOD_PERSISTENT)
    assert not persistent_passed(GOOD_PERSISTENT | change)


# -- shared figures read off step records ------------------------------------------------------
def test_disengages_decel_and_stop_time_on_constructed_records() -> None:
    records = [
        _record(0.0, 0.0, "armed"),
        _record(0.1, 0.5),
        _record(0.2, 1.0),
        _record(0.3, 0.6, "off", "remote_command_timeout"),
        _record(0.4, 0.1, "off", "remote_command_timeout"),
        _record(0.5, 0.0, "off", "remote_command_timeout"),
        _record(0.6, 0.5),
        _record(0.7, 0.0, "fault", "bad_crc"),
    ]
    assert disengages(records) == [(0.3, "remote_command_timeout"), (0.7, "bad_crc")]
    assert max_decel_per_step(records, since=0.0) == pytest.approx(0.5)
    assert max_decel_per_step(records, since=0.6) == pytest.approx(0.5)
    assert max_decel_per_step(records, since=0.3) == pytest.approx(0.5)
    assert max_decel_per_step(records[:4], since=0.2) == pytest.approx(0.4)
    assert max_decel_per_step(records, since=9.0) == 0.0
    assert stopped_at(records, since=0.0) == 0.0
    assert stopped_at(records, since=0.1) == 0.5
    assert stopped_at(records, since=0.55) == 0.7
    assert stopped_at(records[:5], since=0.1) is None
