"""The vehicle plant: the FMI 2 Co-Simulation FMU driven through fmpy, with a cheap step.

Life cycle (instantiate, initialise, reset) goes through fmpy's FMU2Slave; the per-step calls
(setReal, doStep, getReal) go straight to the FMU's C functions with prebuilt ctypes arrays,
because fmpy builds new arrays on every call.
"""

from __future__ import annotations

import ctypes
import shutil
import struct
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import TypeVar

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from sil.fmu_check import check_interface
from sil.fmu_locator import fmu_path
from sil.fmu_variables import VariableNames

STATE_NAMES: tuple[str, ...] = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi")
INPUT_NAMES: tuple[str, ...] = ("v_f", "omega1", "omega2")
# keys accepted by `initial` -> the FMU's initial-pose parameters
INITIAL_PARAMETERS: dict[str, str] = {
    "x_t": "x_t0",
    "y_t": "y_t0",
    "theta_r": "theta_r0",
    "gamma": "gamma0",
    "beta": "beta0",
    "phi": "phi0",
    "v_f": "v_f0",
}
# Where the time sits in a serialised FMU state (fmu/src/snapshot.h): after the 24-byte header.
SNAPSHOT_TIME_OFFSET = 24
T = TypeVar("T")
FMI2_OK = 0
FMI2_WARNING = 1
_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


class FmuError(RuntimeError):
    """An FMI call failed; the message carries what the FMU logged."""


class FmuPlant:
    """One instance of the plant FMU (FMI 2 Co-Simulation), ready to step after construction.

    params: FMU parameters by name (L_f, L_r, d1, d2, gamma_max, phi_max, beta_max, tau_gamma,
    tau_phi, tau_v, h_max, or the initial-pose parameters x_t0 ...); initial: the start pose by state name
    (x_t, y_t, theta_r, gamma, beta, phi, and v_f for the speed lag's initial value). names: the
    FMU's own names for the variables it names differently (sil.fmu_variables); every name in
    and out of this class is the project's.
    """

    def __init__(
        self,
        path: Path | str | None = None,
        *,
        params: Mapping[str, float] | None = None,
        initial: Mapping[str, float] | None = None,
        start_time: float = 0.0,
        instance_name: str = "plant",
        debug_logging: bool = False,
        names: VariableNames | None = None,
    ) -> None:
        self.path = Path(path) if path is not None else fmu_path(2)
        self.model_description = read_model_description(str(self.path))
        names = names or VariableNames()
        check_interface(self.model_description, self.path, params or {}, names)
        variables = self.model_description.modelVariables
        ours = names.ours(v.name for v in variables)  # FMU name -> ours (visible ones only)
        visible = [(ours[v.name], v) for v in variables if v.name in ours]
        self._vr = {name: v.valueReference for name, v in visible}
        self.parameter_names = tuple(n for n, v in visible if v.causality == "parameter")
        self.output_names = tuple(n for n, v in visible if v.causality == "output")
        self._messages: list[str] = []
        self._params: dict[str, float] = {}
        self._time = start_time
        self._start_time = start_time
        self._unzip_dir = extract(str(self.path))
        self._slave = FMU2Slave(
            guid=self.model_description.guid,
            unzipDirectory=self._unzip_dir,
            modelIdentifier=self.model_description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self._callbacks = self._make_callbacks()
        self._instantiated = False
        self._prepare_fast_calls()
        try:
            self._call(
                "fmi2Instantiate",
                lambda: self._slave.instantiate(callbacks=self._callbacks, loggingOn=debug_logging),
            )
            self._instantiated = True
            self._initialize(dict(params or {}), dict(initial or {}))
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ life cycle

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        def logger(_env: object, _name: bytes, status: int, _cat: bytes, message: bytes) -> None:
            self._messages.append(message.decode("utf-8", "replace"))
            del self._messages[:-20]  # keep the recent ones only

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        return callbacks

    def _prepare_fast_calls(self) -> None:
        dll = self._slave.dll
        self._set_real = dll.fmi2SetReal
        self._get_real = dll.fmi2GetReal
        self._do_step = dll.fmi2DoStep
        self._input_vr = (ctypes.c_uint * 3)(*(self._vr[n] for n in INPUT_NAMES))
        self._input_values = (ctypes.c_double * 3)()
        self._output_vr = (ctypes.c_uint * len(self.output_names))(
            *(self._vr[n] for n in self.output_names)
        )
        self._output_values = (ctypes.c_double * len(self.output_names))()
        self._state_index = [self.output_names.index(n) for n in STATE_NAMES]

    def _initialize(self, params: dict[str, float], initial: dict[str, float]) -> None:
        values = {**self._params, **params, **self._initial_parameters(initial)}
        unknown = sorted(set(values) - set(self.parameter_names))
        if unknown:
            raise ValueError(f"unknown FMU parameter(s) {unknown}; known: {self.parameter_names}")
        self._call(
            "fmi2SetupExperiment", lambda: self._slave.setupExperiment(startTime=self._start_time)
        )
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)
        if values:
            names = list(values)
            self._call(
                "fmi2SetReal",
                lambda: self._slave.setReal(
                    [self._vr[n] for n in names], [float(values[n]) for n in names]
                ),
            )
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        self._params = {k: v for k, v in values.items() if k not in INITIAL_PARAMETERS.values()}
        self._time = self._start_time
        self._input_values[:] = [0.0, 0.0, 0.0]
        self._fetch_outputs()

    @staticmethod
    def _initial_parameters(initial: Mapping[str, float]) -> dict[str, float]:
        unknown = sorted(set(initial) - set(INITIAL_PARAMETERS))
        if unknown:
            raise ValueError(
                f"unknown initial state(s) {unknown}; known: {list(INITIAL_PARAMETERS)}"
            )
        return {INITIAL_PARAMETERS[k]: float(v) for k, v in initial.items()}

    def reset(
        self,
        initial: Mapping[str, float] | None = None,
        params: Mapping[str, float] | None = None,
    ) -> None:
        """Back to the start time with a new pose; parameters given earlier are kept."""
        self._call("fmi2Reset", self._slave.reset)
        self._initialize(dict(params or {}), dict(initial or {}))

    def close(self) -> None:
        """Free the instance and the extracted files (idempotent)."""
        slave, self._slave = getattr(self, "_slave", None), None
        if slave is not None:
            if self._instantiated:
                slave.freeInstance()  # also unloads the library
            else:
                slave.freeLibrary()
        unzip_dir, self._unzip_dir = getattr(self, "_unzip_dir", None), None
        if unzip_dir:
            shutil.rmtree(unzip_dir, ignore_errors=True)

    def __enter__(self) -> FmuPlant:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ stepping

    @property
    def time(self) -> float:
        """Simulation time of the FMU [s]."""
        return self._time

    @property
    def params(self) -> dict[str, float]:
        """The parameters set by the caller (the others have the FMU's defaults)."""
        return dict(self._params)

    def set_inputs(self, v_f: float, omega1: float, omega2: float) -> None:
        """Applied from now on; a non-finite value is rejected and the old inputs stay."""
        values = self._input_values
        old = values[:]
        values[0], values[1], values[2] = v_f, omega1, omega2
        if self._set_real(self._component(), self._input_vr, 3, values) > FMI2_WARNING:
            values[:] = old
            raise self._error("fmi2SetReal")

    def do_step(self, dt: float) -> None:
        """Advance by dt seconds (any dt > 0); on error the state and time stay as they were."""
        status = self._do_step(
            self._component(), ctypes.c_double(self._time), ctypes.c_double(dt), 1
        )
        if status > FMI2_WARNING:
            raise self._error("fmi2DoStep")
        self._time += dt
        self._fetch_outputs()

    def outputs(self) -> dict[str, float]:
        """Every output variable (states, axle / hitch positions, headings) after the last step."""
        return dict(zip(self.output_names, self._output_values, strict=True))

    def state(self) -> np.ndarray:
        """[x_t, y_t, theta_r, gamma, beta, phi] after the last step."""
        values = self._output_values
        return np.array([values[i] for i in self._state_index])

    def get(self, names: list[str] | tuple[str, ...]) -> list[float]:
        """Any variables by name (parameters, inputs, outputs, locals)."""
        slave = self._require_slave()
        return self._call("fmi2GetReal", lambda: slave.getReal([self._vr[n] for n in names]))

    # ------------------------------------------------------------------ snapshots

    def save_state(self) -> bytes:
        """The whole FMU state (every variable and the time) as bytes, for `restore_state` on
        this or another FmuPlant (fmi2GetFMUstate + fmi2SerializeFMUstate)."""
        slave = self._require_slave()
        handle = self._call("fmi2GetFMUstate", slave.getFMUstate)
        try:
            return self._call("fmi2SerializeFMUstate", lambda: slave.serializeFMUstate(handle))
        finally:
            slave.freeFMUstate(handle)

    def restore_state(self, data: bytes) -> None:
        """Back to a state from `save_state`: time, states, inputs and parameters. Bytes the FMU
        refuses (corrupt, another model, NaN, unusable parameters) raise FmuError, change nothing."""
        slave = self._require_slave()
        blob = bytes(data)
        handle = self._call("fmi2DeSerializeFMUstate", lambda: slave.deSerializeFMUstate(blob))
        try:
            self._call("fmi2SetFMUstate", lambda: slave.setFMUstate(handle))
        finally:
            slave.freeFMUstate(handle)
        (self._time,) = struct.unpack_from("=d", blob, SNAPSHOT_TIME_OFFSET)
        self._input_values[:] = self.get(list(INPUT_NAMES))
        self._params = dict(zip(self._params, self.get(list(self._params)), strict=True))
        self._fetch_outputs()

    # ------------------------------------------------------------------ helpers

    def _fetch_outputs(self) -> None:
        n = len(self._output_values)
        if self._get_real(self._component(), self._output_vr, n, self._output_values) > 1:
            raise self._error("fmi2GetReal")

    def _require_slave(self) -> FMU2Slave:
        if self._slave is None:
            raise FmuError("the FMU instance is closed")
        return self._slave

    def _component(self) -> object:
        return self._require_slave().component

    def _error(self, function: str) -> FmuError:
        detail = self._messages[-1] if self._messages else "no message logged"
        return FmuError(f"{function} failed: {detail}")

    def _call(self, function: str, call: Callable[[], T]) -> T:
        self._messages.clear()
        try:
            return call()
        except FmuError:
            raise
        except Exception as exc:  # fmpy raises FMICallException / plain Exception
            raise self._error(function) from exc
