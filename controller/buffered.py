"""A CasADi Function called through numpy buffers bound once.

A casadi.Function called from Python converts each argument to a DM and each result back: 150-250
µs per call on the loaded 2-core development machine, more than the arithmetic of the EKF's
prediction. Function.buffer() binds numpy arrays to the inputs and outputs once; a call is then a
copy in, the evaluation and a copy out (a few µs)."""

from __future__ import annotations

import casadi as ca
import numpy as np


class Buffered:
    """f(*args) -> its outputs as dense numpy arrays (vectors flat, matrices in their shape)."""

    def __init__(self, f: ca.Function) -> None:
        inputs = f.sx_in()
        outputs = [ca.densify(out) for out in f.call(inputs)]
        # cse: shared subexpressions evaluated once (the RK4 Jacobian: 15 % fewer instructions)
        self._f = ca.Function(f.name() + "_dense", inputs, outputs, {"cse": True})
        self._buffer, self._evaluate = self._f.buffer()
        self._args = [np.zeros(self._f.nnz_in(i)) for i in range(self._f.n_in())]
        self._results = [np.zeros(self._f.nnz_out(i)) for i in range(self._f.n_out())]
        self._shapes = [self._f.size_out(i) for i in range(self._f.n_out())]
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._results):
            self._buffer.set_res(i, memoryview(r))

    def __call__(self, *args: np.ndarray | float) -> list[np.ndarray]:
        for slot, value in zip(self._args, args, strict=True):
            slot[:] = np.ravel(value, order="F")  # CasADi is column-major
        self._evaluate()
        return [
            r.copy() if shape[1] == 1 else r.reshape(shape, order="F").copy()
            for r, shape in zip(self._results, self._shapes, strict=True)
        ]
