"""Offset-free tracking on a side slope: the FMU slides the whole vehicle at 3 cm/s across the
first row; the robust controller estimates the slide (EKF drift states) and tracks the NMPC's
window shifted against it (time and path formulations), so no steady offset stays. Without the drift estimate the offset is
several cm (the control for the comparison, same plant, same seed)."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.fast import FastOptions, FastSolver
from controller.guidance import Guidance
from controller.reference import scenario_reference
from sil.metrics import errors
from sil.realism import realistic, with_side_slope
from sil.realistic_loop import run_realistic

SLIDE_M_S = 0.03  # across the row (world y; the first row runs along x)
STEPS = 160


def _row_offset(estimate: bool, formulation: str = "time") -> tuple[np.ndarray, object]:
    nmpc = NmpcConfig(solver="fast", N=30, reference=formulation)
    reference = scenario_reference("paper-field", nmpc.Ts)
    realism = with_side_slope(realistic(nmpc), (0.0, SLIDE_M_S), estimate=estimate)
    log, sensed = run_realistic(nmpc, reference, realism, steps=STEPS)
    a = log.arrays()
    if formulation == "path":  # the vehicle keeps its own pace: by position along row 1 (+x)
        xy, row = a["state"][:, 0:2], reference.xy[0]
        mid = (xy[:, 0] - row[0] > 15.0) & (xy[:, 0] - row[0] < 30.0)  # after it is learned
        return xy[mid, 1] - row[1], sensed
    e = errors(reference, a["time"], a["state"][:, 0:2])
    settled = (e["time"] >= 8.0) & (e["time"] <= 15.0)  # mid-row, after the slide is learned
    return np.asarray(e["ey"])[settled], sensed


@pytest.fixture(scope="module")
def offsets() -> dict[bool, tuple[np.ndarray, object]]:
    return {estimate: _row_offset(estimate) for estimate in (False, True)}


def test_the_path_formulation_is_offset_free_too() -> None:
    """Its window is slid the same way (the progress stays measured on the path). Before, it
    ignored the estimate: +5.5 cm mean offset with the slide estimated, +6.1 cm without."""
    ey, sensed = _row_offset(True, "path")
    assert len(ey) > 40 and abs(np.mean(ey)) < 0.005 and np.max(np.abs(ey)) < 0.012
    assert sensed.ekf.x[11] == pytest.approx(SLIDE_M_S, rel=0.2)


def test_without_the_drift_estimate_a_side_slope_leaves_a_steady_offset(offsets: dict) -> None:
    ey, _ = offsets[False]
    assert np.min(np.abs(ey)) > 0.03  # the slide wins a steady 6 cm


def test_with_the_drift_estimate_no_steady_offset_stays(offsets: dict) -> None:
    ey, sensed = offsets[True]
    assert abs(np.mean(ey)) < 0.005 and np.max(np.abs(ey)) < 0.012
    assert sensed.ekf.x[11] == pytest.approx(SLIDE_M_S, rel=0.2)  # the slide, estimated
    assert abs(sensed.ekf.x[10]) < 0.2 * SLIDE_M_S


@pytest.mark.parametrize("reference", ["time", "path"])
@pytest.mark.parametrize("drift", [[np.nan, 0.0], [0.0, 2.0], [0.1], "slope"])
def test_a_bad_drift_is_refused_with_a_clear_error(drift: object, reference: str) -> None:
    nmpc = NmpcConfig(solver="fast", N=10, reference=reference)  # refused before any solve
    solver = FastSolver(nmpc, FastOptions(jit=False))
    guidance = Guidance(nmpc, scenario_reference("paper-field", nmpc.Ts), solver)
    with pytest.raises(ValueError, match="drift must be 2 finite numbers"):
        guidance.step(np.zeros(6), 0, drift=drift)  # type: ignore[arg-type]
