"""A negative time constant or rear length is refused by the FMU itself (through FmuPlant, FMI 2), with
the parameter named, before any step; the zero lag (no actuator dynamics) stays allowed."""

from __future__ import annotations

from pathlib import Path

import pytest

from sil.fmu_plant import FmuError, FmuPlant

NEGATIVE = [("tau_v", -0.1), ("tau_gamma", -0.2), ("tau_phi", -0.3), ("L_r", -0.5)]


@pytest.mark.parametrize(("name", "value"), NEGATIVE)
def test_negative_lags_and_lengths_are_refused(fmu2: Path, name: str, value: float) -> None:
    with pytest.raises(FmuError, match=name):
        FmuPlant(fmu2, params={name: value})


@pytest.mark.parametrize("name", ["tau_v", "tau_gamma", "tau_phi"])
def test_a_zero_lag_is_allowed(fmu2: Path, name: str) -> None:
    plant = FmuPlant(fmu2, params={name: 0.0})
    plant.close()
