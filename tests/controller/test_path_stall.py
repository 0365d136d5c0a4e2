"""A path the vehicle cannot follow ends in a controlled stop naming why, never in a plan that
stands (or creeps) short of the path end while reporting "nmpc"."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controller.guidance import MODE_NMPC, MODE_STOP, Guidance
from scenario import load_scenario
from sil.closed_loop import run_closed_loop
from sil.fmu_plant import FmuPlant

# R = 2.4 m semicircles: the scenario engine accepts them (its limit is 2.3 m), the path
# formulation slows to a creep in the first one (measured: benchmarks/path_cases.py turns_r2.4)
TIGHT = """name = "tight-turns"
[field]
polygon = [[0.0, -2.4], [40.0, -2.4], [40.0, 21.6], [0.0, 21.6]]
crs = "local"
headland_width = 0.0
[path]
working_width = 4.8
row_angle_deg = 0.0
turn = "semicircle"
"""


def test_a_turn_too_tight_to_follow_ends_in_a_stop_naming_the_stall(tmp_path: Path) -> None:
    (tmp_path / "tight.toml").write_text(TIGHT)
    scenario = load_scenario(str(tmp_path / "tight.toml"))
    config = scenario.nmpc_config(reference="path")
    reference = scenario.reference(config.Ts)
    guidance = Guidance(config, reference)
    initial = {"x_t": 36.0, "y_t": 0.0, "theta_r": 0.0, "gamma": 0.0, "beta": 0.0, "phi": 0.0}
    with FmuPlant(params=scenario.plant_params(), initial=initial) as plant:
        log = run_closed_loop(config, reference, plant, steps=360, guidance=guidance)
    a = log.arrays()
    stopped = np.flatnonzero(a["mode"] == MODE_STOP)
    assert stopped.size and set(a["mode"][: stopped[0]]) == {MODE_NMPC}
    assert "stalled at s = 4" in guidance.stop_reason and "short of the path end" in a["status"][-1]
    assert a["progress"][-1] < 45.0  # in the first turn (s = 40 .. 47.5), not at the path end
    assert abs(a["applied"][-1, 0]) < 1e-6  # the stop ramps to standstill
