"""Raw FMI 2 / FMI 3 instances of the plant FMUs through fmpy, with the messages they log."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

from sil.fmu_locator import fmu_path


class Logged(list):
    """Messages as "status:text"; `categories` holds the category of each."""

    def __init__(self) -> None:
        super().__init__()
        self.categories: list[str] = []

    def last(self) -> str:
        return self[-1] if self else ""

    def add(self, status: int, category: bytes, message: bytes) -> None:
        self.append(f"{status}:{message.decode()}")
        self.categories.append(category.decode())


def fmi2_callbacks(log: Logged) -> fmi2CallbackFunctions:
    def logger(_env, _name, status, category, message) -> None:
        log.add(status, category, message)

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    return callbacks


def status_of(call) -> int:
    """The FMI status of a call fmpy turns into an exception."""
    try:
        call()
    except FMICallException as exc:
        return exc.status
    return 0


class Fmi2:
    """A raw FMI 2 instance (CS or ME) and the messages it logged."""

    def __init__(self, path: Path, kind: type = FMU2Slave, logging_on: bool = False) -> None:
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = kind(
            guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier
        )
        self.log = Logged()
        self.fmu.instantiate(callbacks=fmi2_callbacks(self.log), loggingOn=logging_on)

    def init(self, stop_time: float | None = None, **params: float) -> None:
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.fmu.exitInitializationMode()

    def set(self, **values: float) -> None:
        if values:
            self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def expect_error(self, call, *fragments: str) -> None:
        with pytest.raises(Exception, match="error"):
            call()
        for fragment in fragments:
            assert fragment in self.log.last(), self.log.last()
        assert self.log.last().startswith("3:")  # logged with status fmi2Error

    def close(self) -> None:
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


class Fmi3:
    def __init__(self, logging_on: bool = False) -> None:
        path = fmu_path(3)
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = FMU3Slave(
            guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier
        )
        self.log = Logged()

        def logger(_env, status, category, message) -> None:
            self.log.add(status, category, message)

        self._logger = fmi3LogMessageCallback(logger)
        self.fmu.instantiate(logMessage=self._logger, loggingOn=logging_on)

    def close(self) -> None:
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)
