"""Black-box tests of the plant FMUs; they need `make fmu` first (done by `make test`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sil.fmu_locator import fmu_path


@pytest.fixture(scope="session")
def fmu2() -> Path:
    return fmu_path(2)


@pytest.fixture(scope="session")
def fmu3() -> Path:
    return fmu_path(3)
