"""The path's speeds hold for the trailer itself, also where the tractor unwinds at a turn's end
(the progress rate alone was capped: the trailer ran 1.42 m/s there against v_turn = 1.3)."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.guidance import Guidance
from controller.reference import TURN, paper_field
from sil.closed_loop import metrics_for, run_closed_loop
from sil.fmu_plant import FmuPlant

REF = paper_field()
V_TURN = 1.3  # the paper field's planned turn speed (m/s)


def test_the_trailer_keeps_the_turn_speed_through_the_first_turn() -> None:
    # engaged standing on row 1, 10 m before the first turn: the guidance joins the path there
    initial = {"x_t": 30.0, "y_t": 0.0, "theta_r": 0.0, "gamma": 0.0, "beta": 0.0, "phi": 0.0}
    config = NmpcConfig(solver="fast", reference="path")
    guidance = Guidance(config, REF)
    with FmuPlant(initial=initial) as plant:
        log = run_closed_loop(config, REF, plant, steps=230, guidance=guidance)
    a = log.arrays()
    assert a["progress"][0] == pytest.approx(30.0, abs=0.05) and set(a["mode"]) == {"nmpc"}
    assert a["progress"][-1] > 58.0  # through the whole turn (s = 40 .. 55.7) and out of it
    path = metrics_for(log, REF)["tracking"]["path"]
    assert path["speed_turn_max"] <= V_TURN + 0.05
    assert path["speed_straight_max"] <= 1.923 + 0.05
    assert path["cross_track_turn_max"] < 0.12
    # the speed metric is the trailer's: its own positions, labelled by the nearest path part
    xy = a["state"][:, :2]
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) / config.Ts
    in_turn = np.asarray(REF.follow(xy)["label"])[:-1] == TURN
    assert path["speed_turn_max"] == pytest.approx(float(speed[in_turn].max()))
