"""The run id in the contract: round trips, hostile values refused, and the tracker's verdicts."""

from __future__ import annotations

import json

import pytest

from contract import Command, ContractError, GatewayAck, Measurement, PlantState, decode, encode
from contract.runs import RETIRED_KEPT, RunTracker

MESSAGES = (
    PlantState(seq=3, t=0.3, x=(0.0,) * 6, run="a1b2c3d4e5f60718"),
    Command(seq=3, t=0.3, u=(1.0, 0.0, 0.0), run="a1b2c3d4e5f60718"),
    GatewayAck(seq=3, t=0.3, counter=4, run="a1b2c3d4e5f60718"),
    Measurement(seq=3, t=0.3, readings=(), run="a1b2c3d4e5f60718"),
)


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.TYPE)
def test_run_id_round_trips_and_may_be_absent(message: object) -> None:
    assert decode(encode(message), type(message)) == message
    obj = json.loads(encode(message))
    del obj["run"]  # a writer from before run ids
    assert decode(json.dumps(obj).encode(), type(message)).run == ""


@pytest.mark.parametrize(
    "run", [5, None, True, ["a"], {"a": 1}, "x" * 65, "a/b", "a*", "tab\t", "é", "a b", "run\n"]
)
@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: m.TYPE)
def test_hostile_run_ids_are_refused(message: object, run: object) -> None:
    obj = json.loads(encode(message))
    obj["run"] = run
    with pytest.raises(ContractError, match="'run' must be a run id"):
        decode(json.dumps(obj).encode(), type(message))


def test_tracker_starts_new_runs_and_ignores_replaced_ones() -> None:
    runs = RunTracker()
    assert runs.classify("") == "current"  # no id: never a switch
    assert runs.classify("first") == "current"  # the first run needs no reset
    assert runs.classify("first") == "current"
    assert runs.classify("second") == "new"
    assert runs.classify("") == "current"
    assert runs.classify("first") == "old"  # a late sample of the replaced run
    assert runs.current == "second" and runs.new_runs == 1 and runs.old_samples == 1


def test_tracker_forgets_only_beyond_its_memory() -> None:
    runs = RunTracker()
    for i in range(RETIRED_KEPT + 2):
        runs.classify(f"run{i}")
    assert runs.classify(f"run{RETIRED_KEPT}") == "old"
    assert runs.classify("run0") == "new"  # too old to remember: counts as a new run
