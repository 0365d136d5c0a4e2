"""The path-following controller's jackknife limit on both sides (a mutant of it survived every
guidance test): a plant beta below beta_max + 5 deg is tracked, at or beyond it is a stop."""

from __future__ import annotations

import numpy as np
import pytest

from controller.config import NmpcConfig
from controller.guidance import ANGLE_LIMIT, BETA_MARGIN, MODE_STOP, Guidance
from controller.model import NX
from controller.reference import paper_field

CFG = NmpcConfig(reference="path")
REF = paper_field()
LIMIT = CFG.beta_max + BETA_MARGIN


@pytest.mark.parametrize(("beta", "stops"), [(LIMIT - 0.01, False), (LIMIT + 0.01, True)])
def test_the_jackknife_stop_is_at_beta_max_plus_5_degrees(beta: float, stops: bool) -> None:
    assert LIMIT < ANGLE_LIMIT  # the path limit is the tighter one
    x = np.zeros(NX)
    x[4] = beta
    cmd = Guidance(CFG, REF).step(x, 0, u_applied=np.zeros(3))
    assert ("jackknife" in cmd.status) is stops, cmd.status
    if stops:
        assert cmd.mode == MODE_STOP
