"""A compiled step called directly through ctypes, on work arrays this process owns.

`casadi.external` hands the step fresh work arrays on every call, so the DAQP step could not
keep its working set from one step to the next. `LoadedCall` owns them (numpy arrays, like
`BufferedCall`'s inputs and outputs), so the step starts each QP from the last one's
working set (`abi.STEP_IW`); `reset` zeroes the tag that allows it, and `iterations` reads
DAQP's iteration count of the last call from iw, and `allocate` hands the step a new
allocation (`<symbol>_allocate` on these arrays). The numbers are those of the same C
through `casadi.external` started cold (the warm and the cold solution agree to the
solver's tolerance: tests/test_compact_step.py).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np

from uuv_casadi.buffered import BufferedCall, InputRefused
from uuv_casadi.codegen.abi import STEP_IW, WarmStart
from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.formulation.signature import INPUT_LIMIT, StepStatus

_WARM = STEP_IW.index("warm")
_ITERATIONS = STEP_IW.index("iterations")
_START = STEP_IW.index("start")


class LoadedCall(BufferedCall):
    """`function` (the step as loaded by `casadi.external`, for its signature) run from
    `library` by its C symbol; `warm_start`: the step keeps DAQP's working set in iw. The
    step applies the input rule itself (`INPUT_LIMIT`): a refused call raises
    `InputRefused`."""

    refuses_beyond = INPUT_LIMIT

    def __init__(self, function: ca.Function, library: Path, warm_start: bool) -> None:
        self._allocate(function)
        symbol = function.name()
        try:
            lib = ctypes.CDLL(str(library))
            step, work = getattr(lib, symbol), getattr(lib, f"{symbol}_work")
        except (OSError, AttributeError) as exc:
            raise CodegenError(f"cannot load {symbol} from {library} ({exc})") from None
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work.restype = ctypes.c_int
        if work(*(ctypes.byref(s) for s in sizes)) != 0:
            raise CodegenError(f"{symbol}_work in {library} failed")
        sz_arg, sz_res, sz_iw, sz_w = (max(1, s.value) for s in sizes)
        self._iw = np.zeros(sz_iw, dtype=np.int64)  # casadi_int: long long
        self._w = np.zeros(sz_w)
        self._arg = (ctypes.c_void_p * sz_arg)(*(v.ctypes.data for v in self._in.values()))
        self._res = (ctypes.c_void_p * sz_res)(*(v.ctypes.data for v in self._out.values()))
        step.restype = ctypes.c_int
        step.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._allocate_symbol = getattr(lib, f"{symbol}_allocate", None)
        self._step = step
        self._pointers = (self._arg, self._res, self._iw.ctypes.data, self._w.ctypes.data, 0)
        self._library = lib  # keeps the shared object mapped
        self._warm_start = warm_start

    @property
    def iterations(self) -> int | None:
        """DAQP's iterations in the last call (None for a step that does not report them)."""
        return int(self._iw[_ITERATIONS]) if self._warm_start else None

    @property
    def start(self) -> WarmStart | None:
        """How the last call's QP started (None for a step that does not say)."""
        return WarmStart(int(self._iw[_START])) if self._warm_start else None

    @property
    def takes_allocation(self) -> bool:
        """Whether `allocate` can hand this step a new allocation (a DAQP step's)."""
        return self._allocate_symbol is not None and self._warm_start

    def allocate(self, pinv: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """From the next call on, the step's thrust rows are pinv u within [lower, upper]
        [N] (`<symbol>_allocate`, generate.py: the allocation region of the work array
        this call owns), and the next QP starts cold. CodegenError for a step that takes
        no runtime allocation (qrqp, or a library built before it could)."""
        allocate = self._allocate_symbol
        if not self.takes_allocation:
            raise CodegenError(f"{self.function.name()} takes no runtime allocation")
        columns = (np.ravel(pinv, order="F"), lower, upper)
        values = [np.ascontiguousarray(v, dtype=float) for v in columns]
        allocate.restype = ctypes.c_int
        allocate.argtypes = [ctypes.c_void_p] * 5
        pointers = (v.ctypes.data for v in values)
        if allocate(self._iw.ctypes.data, self._w.ctypes.data, *pointers) != 0:
            raise CodegenError(f"{self.function.name()} takes no runtime allocation")
        self.reset()

    def reset(self) -> None:
        """Start the next call cold (zero the working set's tag)."""
        if self._warm_start:
            self._iw[_WARM] = 0

    def run(self) -> dict[str, np.ndarray]:
        status = self._step(*self._pointers)
        if status != 0:  # refused or failed: no working set to start the next QP from
            self.reset()
            error = InputRefused if status == StepStatus.INPUT_REFUSED else RuntimeError
            raise error(f"{self.function.name()} failed (status {status})")
        return self._out
