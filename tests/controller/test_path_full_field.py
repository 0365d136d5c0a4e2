"""The issue's acceptance on the whole paper field (slow): the default (path) formulation after a
15 s operator stop covers every metre, holds the paper's bands and the path's speeds."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.model import STATE_NAMES
from controller.reference import paper_field
from sil.closed_loop import metrics_for, run_closed_loop, start_state
from sil.fmu_plant import FmuPlant
from sil.operator_events import OperatorStop

REF = paper_field()


@pytest.mark.slow
def test_the_whole_field_after_a_15_s_stop() -> None:
    config = NmpcConfig(solver="fast")  # the default formulation: path
    assert config.reference == "path"
    stops = (OperatorStop(at_s=10.0, stop_for_s=15.0),)
    initial = dict(zip(STATE_NAMES, map(float, start_state(config, REF)), strict=True))
    with FmuPlant(initial=initial) as plant:
        log = run_closed_loop(config, REF, plant, stops=stops)
    a, path = log.arrays(), metrics_for(log, REF)["tracking"]["path"]
    assert path["missed_m"] <= 0.5 and path["completed"] > 0.998
    assert path["cross_track_straight_mid_max"] < 0.01 and path["cross_track_turn_max"] < 0.12
    assert path["speed_turn_max"] <= 1.3 + 0.05 and path["speed_straight_max"] <= 1.923 + 0.05
    assert np.min(a["applied"][:, 0]) >= 0.0  # no reversing (not allowed by default)
    assert np.max(np.abs(a["state"][:, 4])) < config.beta_max
    assert "stop" not in set(a["mode"])  # finished, not a controlled stop
