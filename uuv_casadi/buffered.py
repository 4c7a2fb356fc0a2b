"""A numeric CasADi Function called on preallocated numpy buffers: the hot-path call of
the plant, the mother ship's motion and the MPC step (no DM conversions per call)."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np


class InputRefused(RuntimeError):
    """The Function refused its inputs by its own input rule (nothing was evaluated)."""


class BufferedCall:
    """A numeric CasADi Function called on preallocated numpy buffers (its FunctionBuffer):
    inputs by name (the others stay zero), outputs by name as flat column-major arrays
    that the next call overwrites. A call costs copying in and out (a few us) where
    `f(...)` builds DMs from numpy and back (60-190 us); the numbers are the same. Needs
    dense inputs and outputs; one per Function and thread (it owns its buffers). The
    inputs are views into one array (`inputs`), so a check of all of them is one
    reduction."""

    def __init__(self, function: ca.Function) -> None:
        dense = all(function.sparsity_in(i).is_dense() for i in range(function.n_in())) and all(
            function.sparsity_out(i).is_dense() for i in range(function.n_out())
        )
        if not dense:
            raise ValueError(f"{function.name()}: a buffered call needs dense inputs and outputs")
        self._allocate(function)
        self._buffer, self._trigger = function.buffer()
        for i, name in enumerate(function.name_in()):
            self._buffer.set_arg(i, memoryview(self._in[name]))
        for i, name in enumerate(function.name_out()):
            self._buffer.set_res(i, memoryview(self._out[name]))

    def _allocate(self, function: ca.Function) -> None:
        """The numpy buffers of `function`'s inputs (one array, `inputs`) and outputs."""
        self.function = function
        sizes = [function.nnz_in(i) for i in range(function.n_in())]
        self.inputs = np.zeros(sum(sizes))
        ends = np.cumsum(sizes)
        self._in = {
            n: self.inputs[end - size : end]
            for n, size, end in zip(function.name_in(), sizes, ends, strict=True)
        }
        self._views: dict[str, dict[tuple[int, ...], np.ndarray]] = {}
        for i, name in enumerate(function.name_in()):  # the shapes a value may come in
            flat, shape = self._in[name], function.size_in(i)
            views = {shape: flat.reshape(shape, order="F")}
            if 1 in shape:  # a vector (or a scalar) may come flat
                views[(flat.size,)] = flat
            if shape == (1, 1):
                views[()] = flat
            self._views[name] = views
        self._out = {n: np.zeros(function.nnz_out(n)) for n in function.name_out()}
        self._view_list = list(self._views.items())

    def __call__(self, **inputs: Any) -> dict[str, np.ndarray]:
        self.load(**inputs)
        return self.run()

    def load_inputs(self, inputs: Any) -> None:
        """`load` from a dataclass of inputs (`StepInputs`), field by field in order."""
        for name, views in self._view_list:
            value = getattr(inputs, name)
            shape = value.shape if isinstance(value, np.ndarray) else np.shape(value)
            view = views.get(shape)
            if view is not None:
                view[...] = value
            else:
                self._in[name][:] = np.ravel(value, order="F")

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        """The output buffers by name (flat, column-major; `run` overwrites them)."""
        return self._out

    def load(self, **inputs: Any) -> None:
        """Copy inputs (by name, column-major) into the buffers; the others keep theirs."""
        for name, value in inputs.items():
            shape = value.shape if isinstance(value, np.ndarray) else np.shape(value)
            view = self._views[name].get(shape)
            if view is not None:
                view[...] = value
            else:
                self._in[name][:] = np.ravel(value, order="F")

    #: The QP iterations of the last run, where the Function reports them (`codegen.loaded`).
    iterations: int | None = None
    #: The input magnitude beyond which `run` raises `InputRefused` by itself (None: the
    #: Function has no input rule of its own).
    refuses_beyond: float | None = None

    def reset(self) -> None:
        """Forget what one run leaves for the next: nothing, for a CasADi Function."""

    def run(self) -> dict[str, np.ndarray]:
        """Evaluate on the loaded inputs; the outputs by name (overwritten by the next)."""
        self._trigger()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"{self.function.name()} failed (status {self._buffer.ret()})")
        return self._out
