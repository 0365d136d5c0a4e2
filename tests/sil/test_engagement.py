"""The run's engagement record: first engage, each disengagement, its exit code and recovery."""

from __future__ import annotations

from dataclasses import dataclass

from sil.engagement import disengagements, engagement_line, engagement_metrics


@dataclass(frozen=True)
class Applied:
    state: str
    exit_code: str = "none"

    @property
    def engaged(self) -> bool:
        return self.state == "engaged"


@dataclass(frozen=True)
class Step:
    t: float
    applied: Applied


def _steps(states: str, codes: dict[int, str] | None = None) -> list[Step]:
    """One step per letter every 0.1 s: o off, a armed, e engaged, f fault."""
    names = {"o": "off", "a": "armed", "e": "engaged", "f": "fault"}
    codes = codes or {}
    return [
        Step(round(0.1 * i, 9), Applied(names[c], codes.get(i, "none")))
        for i, c in enumerate(states)
    ]


def test_a_fault_mid_run_and_a_stop_at_the_end_are_both_recorded() -> None:
    #          0123456789012
    steps = _steps("ooaeeeffoaeeo", {6: "counter_jump", 7: "counter_jump", 12: "commanded_off"})
    offs = disengagements(steps)
    assert [(d.t, d.exit_code, d.reengaged_t) for d in offs] == [
        (0.6, "counter_jump", 1.0),
        (1.2, "commanded_off", None),
    ]
    metrics = engagement_metrics(steps)
    assert metrics == {
        "first_engaged_s": 0.3,
        "engaged_fraction": 0.5,  # 5 of the 10 steps from the first engage
        "disengagements": [
            {"t": 0.6, "exit_code": "counter_jump", "reengaged_after_s": 0.4},
            {"t": 1.2, "exit_code": "commanded_off", "reengaged_after_s": None},
        ],
    }
    line = engagement_line(metrics)
    assert line.startswith("ECU: engaged from 0.30 s; **left engaged 2×** (")
    assert "counter_jump at 0.60 s, re-engaged 0.40 s later" in line
    assert "commanded_off at 1.20 s, not re-engaged" in line


def test_engaged_throughout_and_never_engaged() -> None:
    steps = _steps("oaeeee")
    assert disengagements(steps) == []
    metrics = engagement_metrics(steps)
    assert metrics == {"first_engaged_s": 0.2, "engaged_fraction": 1.0, "disengagements": []}
    assert engagement_line(metrics) == "ECU: engaged from 0.20 s, never left engaged."
    never = engagement_metrics(_steps("oaoao"))
    assert never == {"first_engaged_s": None, "engaged_fraction": 0.0, "disengagements": []}
    assert engagement_line(never) == engagement_line(None) == "ECU: never engaged."


def test_an_engage_on_the_first_step_and_off_before_it_are_not_disengagements() -> None:
    steps = _steps("eoe")  # engaged at 0.0, off at 0.1, back at 0.2
    assert [(d.t, d.reengaged_t) for d in disengagements(steps)] == [(0.1, 0.2)]
    assert disengagements(_steps("ooo")) == [] and disengagements([]) == []
    assert engagement_metrics(steps)["engaged_fraction"] == round(2 / 3, 6)
