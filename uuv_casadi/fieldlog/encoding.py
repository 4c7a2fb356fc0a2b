"""Fast CDR encoding of fixed-shape ROS 2 messages: `mcap-ros2-support` encodes a shape
once, with marker values in its numbers; each message is then that byte string with its
numbers written in place (float64 fields and header stamps), about 100 times faster than
encoding field by field, and the same bytes the library would write.

A shape is fixed when its strings and array lengths are: a `Template` is made per shape
(per frame names, per horizon length), its markers found once and checked to be unique.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

_CDR_HEADER = 4  # CDR's encapsulation header; the body's alignment starts after it


def _float_marker(k: int) -> float:
    return 1.2345678901234567e300 * (1.0 + k * 2.0**-30)


def _sec_marker(k: int) -> int:
    return 1_900_000_000 + 7919 * k


def _nanosec_marker(k: int) -> int:
    return 990_000_000 + 7907 * k


class Template:
    """One message shape: `build(floats, stamps)` makes its dict from `n_floats` numbers
    and `n_stamps` ROS times [ns] (the fields to patch); `encode` is the library's encoder
    of its type."""

    def __init__(
        self,
        encode: Callable[[Any], bytes],
        build: Callable[[Sequence[float], Sequence[tuple[int, int]]], dict],
        n_floats: int,
        n_stamps: int = 0,
    ) -> None:
        floats = [_float_marker(k) for k in range(n_floats)]
        stamps = [(_sec_marker(k), _nanosec_marker(k)) for k in range(n_stamps)]
        data = bytes(encode(build(floats, stamps)))
        self._data = data
        padded = data + bytes(-(len(data) - _CDR_HEADER) % 8)  # whole float64 words
        body = np.frombuffer(padded, dtype=np.uint8, offset=_CDR_HEADER)
        at = [_CDR_HEADER + 8 * _find(body.view("<f8"), f) for f in floats]
        self._runs: list[tuple[struct.Struct, int, int, int]] = []  # (format, offset, lo, hi)
        lo = 0
        for k in range(1, n_floats + 1):  # runs of adjacent numbers: one pack each
            if k == n_floats or at[k] != at[k - 1] + 8:
                self._runs.append((struct.Struct(f"<{k - lo}d"), at[lo], lo, k))
                lo = k
        halves = body.view("<u4")
        self._stamps = []
        for sec, nanosec in stamps:
            where = _CDR_HEADER + 4 * _find(halves, sec)
            if _CDR_HEADER + 4 * _find(halves, nanosec) != where + 4:
                raise ValueError("a stamp's nanoseconds do not follow its seconds")
            self._stamps.append(where)

    def __call__(self, floats: Sequence[float], stamps_ns: Sequence[int] = ()) -> bytes:
        """The message's bytes with `floats` and `stamps_ns` [ns] in their fields."""
        buffer = bytearray(self._data)
        for fmt, offset, lo, hi in self._runs:
            fmt.pack_into(buffer, offset, *floats[lo:hi])
        for offset, ns in zip(self._stamps, stamps_ns, strict=True):
            _STAMP.pack_into(buffer, offset, *divmod(ns, 1_000_000_000))
        return bytes(buffer)


_STAMP = struct.Struct("<iI")


def _find(values: np.ndarray, marker: float | int) -> int:
    where = np.flatnonzero(values == marker)
    if len(where) != 1:
        raise ValueError(f"a template marker was found {len(where)} times (expected once)")
    return int(where[0])
