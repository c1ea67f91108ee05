"""Low-overhead calls of a ``casadi.Function`` through its memory buffers.

A regular ``Function.__call__`` from Python converts its arguments and costs several µs; through
``Function.buffer()`` the evaluation reads and writes preallocated numpy arrays and costs well
under a µs. Inputs and outputs are dense and column-major (CasADi's layout).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["BufferedFunction"]


class BufferedFunction:
    """Wrap a CasADi Function; write the inputs into ``self.inputs[i]``, call, read ``self.outputs``."""

    __slots__ = ("_buffer", "_call", "function", "inputs", "outputs")

    def __init__(self, function: ca.Function) -> None:
        for i in range(function.n_in()):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"input {i} of {function.name()} is sparse; dense inputs required")
        if any(function.nnz_out(i) != function.numel_out(i) for i in range(function.n_out())):
            sx_in = [ca.SX.sym(f"i{i}", function.size_in(i)) for i in range(function.n_in())]
            sx_out = function.call(sx_in)
            function = ca.Function(function.name() + "_dense", sx_in, [ca.densify(o) for o in sx_out])
        self.function = function
        self.inputs = [np.zeros(function.numel_in(i)) for i in range(function.n_in())]
        self.outputs = [np.zeros(function.numel_out(i)) for i in range(function.n_out())]
        self._buffer, self._call = function.buffer()
        for i, arr in enumerate(self.inputs):
            self._buffer.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(arr))

    def __call__(self) -> list[np.ndarray]:
        """Evaluate with the current ``inputs``; returns the (reused) output arrays."""
        self._call()
        return self.outputs
