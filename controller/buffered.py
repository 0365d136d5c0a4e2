"""A CasADi Function called through numpy buffers bound once.

A casadi.Function called from Python converts each argument to a DM and each result back: 150-250
µs per call on the loaded 2-core development machine, more than the arithmetic of the EKF's
prediction. Function.buffer() binds numpy arrays to the inputs and outputs once; a call is then a
copy in, the evaluation and a copy out (a few µs). Inputs that never change (a configuration's
parameters) are bound once and not passed again."""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np


class Buffered:
    """f(*args) -> its outputs as numpy arrays (vectors flat, matrices in their shape, in
    Fortran order); f's outputs must be dense. `fixed`: input index -> a value bound once; args
    are the others, in order."""

    def __init__(
        self, f: ca.Function, fixed: Mapping[int, np.ndarray | float] | None = None
    ) -> None:
        fixed = fixed or {}
        self._f = f  # kept alive: the buffer evaluates it
        self._buffer, self._evaluate = f.buffer()
        slots = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        # each input as its shape (a column-major view of its slot): a value of any layout is
        # copied in by one assignment
        views = [_view(slot, f.size_in(i)) for i, slot in enumerate(slots)]
        for i, value in fixed.items():
            views[i][...] = value
        self._inputs = [view for i, view in enumerate(views) if i not in fixed]
        results = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        self._outputs = [_view(r, f.size_out(i)) for i, r in enumerate(results)]
        for i, slot in enumerate(slots):
            self._buffer.set_arg(i, memoryview(slot))
        for i, r in enumerate(results):
            self._buffer.set_res(i, memoryview(r))
        self._slots = slots  # the buffer holds pointers into these

    def __call__(self, *args: np.ndarray | float) -> list[np.ndarray]:
        for view, value in zip(self._inputs, args, strict=True):
            view[...] = value
        self._evaluate()
        return [out.copy(order="K") for out in self._outputs]


def _view(slot: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """slot as a vector (a column) or as its matrix, column-major (CasADi's layout)."""
    return slot if shape[1] == 1 else slot.reshape(shape, order="F")
