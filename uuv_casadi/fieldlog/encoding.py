"""Fast CDR encoding of fixed-shape ROS 2 messages: `mcap-ros2-support` encodes a shape
once, with marker values in its fields; each message is then that byte string with its
numbers (float64 fields, header stamps) and fixed-width texts written in place, about 100
times faster than encoding field by field, and the bytes the library would write.

A shape is fixed when its strings' lengths and its arrays' lengths are: a `Template` is
made per shape (per frame names, per horizon length), its markers found once and checked
to be unique.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

_CDR_HEADER = 4  # CDR's encapsulation header; the body's alignment starts after it
_STAMP = struct.Struct("<iI")
_VECTORISED = 48  # fields from which numpy's scatter beats one pack per run


def _float_marker(k: int) -> float:
    return 1.2345678901234567e300 * (1.0 + k * 2.0**-30)


def _sec_marker(k: int) -> int:
    return 1_900_000_000 + 7919 * k


def _nanosec_marker(k: int) -> int:
    return 990_000_000 + 7907 * k


def _text_marker(k: int, width: int) -> str:
    return f"~{k:0{width - 1}d}"[:width] if width > 1 else chr(0x7E - k)


class Template:
    """One message shape: `build(floats, stamps, texts)` makes its dict from `n_floats`
    numbers, `n_stamps` ROS times (sec, nanosec) and texts of `text_widths` characters
    (the fields to patch); `encode` is the library's encoder of its type."""

    def __init__(
        self,
        encode: Callable[[Any], bytes],
        build: Callable[..., dict],
        n_floats: int,
        n_stamps: int = 0,
        text_widths: Sequence[int] = (),
    ) -> None:
        floats = [_float_marker(k) for k in range(n_floats)]
        stamps = [(_sec_marker(k), _nanosec_marker(k)) for k in range(n_stamps)]
        texts = [_text_marker(k, w) for k, w in enumerate(text_widths)]
        data = bytes(encode(build(floats, stamps, texts) if texts else build(floats, stamps)))
        self._data = data
        self._padded = data + bytes(-(len(data) - _CDR_HEADER) % 8)  # whole float64 words
        body = np.frombuffer(self._padded, dtype=np.uint8, offset=_CDR_HEADER)
        words, halves = body.view("<f8"), body.view("<u4")
        self._words = np.array([_find(words, f) for f in floats], dtype=np.intp)
        self._sec = np.array([_find(halves, s) for s, _ in stamps], dtype=np.intp)
        nanosec = np.array([_find(halves, n) for _, n in stamps], dtype=np.intp)
        if not np.array_equal(nanosec, self._sec + 1):
            raise ValueError("a stamp's nanoseconds do not follow its seconds")
        self._texts = []
        for text in texts:
            where = data.find(text.encode())
            if where < 0 or data.find(text.encode(), where + 1) >= 0:
                raise ValueError("a template's text marker was not found exactly once")
            self._texts.append((where, len(text)))
        self._vectorised = n_floats + n_stamps >= _VECTORISED
        at = [_CDR_HEADER + 8 * int(w) for w in self._words]
        self._runs: list[tuple[struct.Struct, int, int, int]] = []  # (format, offset, lo, hi)
        lo = 0
        for k in range(1, n_floats + 1):  # runs of adjacent numbers: one pack each
            if k == n_floats or at[k] != at[k - 1] + 8:
                self._runs.append((struct.Struct(f"<{k - lo}d"), at[lo], lo, k))
                lo = k
        self._stamp_at = [_CDR_HEADER + 4 * int(s) for s in self._sec]

    def __call__(
        self, floats: Sequence[float], stamps_ns: Sequence[int] = (), texts: Sequence[str] = ()
    ) -> bytes:
        """The message's bytes with `floats`, `stamps_ns` [ns] and `texts` (each exactly
        its width) in their fields."""
        if self._vectorised:
            buffer = bytearray(self._padded)
            body = np.frombuffer(buffer, dtype=np.uint8, offset=_CDR_HEADER)
            body.view("<f8")[self._words] = floats
            if len(self._sec):
                sec, nanosec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
                halves = body.view("<u4")
                halves[self._sec], halves[self._sec + 1] = sec, nanosec
            del body
            buffer = buffer[: len(self._data)]
        else:
            buffer = bytearray(self._data)
            for fmt, offset, lo, hi in self._runs:
                fmt.pack_into(buffer, offset, *floats[lo:hi])
            for offset, ns in zip(self._stamp_at, stamps_ns, strict=True):
                _STAMP.pack_into(buffer, offset, *divmod(ns, 1_000_000_000))
        for (offset, width), text in zip(self._texts, texts, strict=True):
            encoded = text.encode()
            if len(encoded) != width:
                raise ValueError(f"text {text!r} is not {width} bytes wide")
            buffer[offset : offset + width] = encoded
        return bytes(buffer)


def _find(values: np.ndarray, marker: float | int) -> int:
    where = np.flatnonzero(values == marker)
    if len(where) != 1:
        raise ValueError(f"a template marker was found {len(where)} times (expected once)")
    return int(where[0])
