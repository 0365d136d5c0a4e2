"""Black-box tests of the plant FMUs; they need `make fmu` first (done by `make test`).
Fixtures: the FMU paths, and fresh raw FMI 2 instances (co-simulation `cs`, model exchange `me`)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy.fmi2 import FMU2Model
from raw_fmu import Fmi2

from sil.fmu_locator import fmu_path


@pytest.fixture(scope="session")
def fmu2() -> Path:
    return fmu_path(2)


@pytest.fixture(scope="session")
def fmu3() -> Path:
    return fmu_path(3)


@pytest.fixture
def cs() -> Iterator[Fmi2]:
    fmu = Fmi2(fmu_path(2))
    yield fmu
    fmu.close()


@pytest.fixture
def me() -> Iterator[Fmi2]:
    fmu = Fmi2(fmu_path(2), FMU2Model)
    yield fmu
    fmu.close()
