"""One look for every figure: fonts, one colour per kind of signal, labelled reference lines.

Every figure of the package (`plots.run`, `plots.replay_figure`, `campaign.figures`) is
drawn inside `styled` (matplotlib's ``rc_context``: the fonts and grid of `RC`) and takes its
colours from `COLOR`, so truth is the same blue and a limit the same red in every PNG. A
line a reader must be able to name (a limit, a threshold, a phase switch, the sea
surface, where a run ended and why) goes through a helper here that gives it a legend
entry once per axes. Axis labels carry their unit: `axis_label("depth z", "m")`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import ParamSpec, TypeVar

import matplotlib
import numpy as np
from matplotlib.axes import Axes

P = ParamSpec("P")
R = TypeVar("R")

#: Fonts and grid of every figure (points; a figure is read at ~120 dpi on a page).
RC = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 8.0,
    "legend.framealpha": 0.85,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.dpi": 120,
}

#: One colour per kind of signal, the same in every figure.
COLOR = {
    "truth": "tab:blue",
    "estimate": "tab:orange",
    "reference": "black",
    "tracked": "tab:gray",
    "ship": "tab:green",
    "ship_estimate": "tab:olive",
    "horizontal": "tab:blue",
    "vertical": "tab:purple",
    "roll": "tab:purple",
    "pitch": "tab:brown",
    "limit": "tab:red",
    "threshold": "crimson",
    "budget": "tab:red",
    "switch": "dimgray",
    "close_range": "tab:orange",
    "surface": "deepskyblue",
    "docked": "tab:green",
    "failed": "tab:red",
    "ended": "black",
    "usbl used": "tab:blue",
    "usbl rejected": "lightskyblue",
    "optical used": "tab:green",
    "optical rejected": "tab:pink",
}


def styled(func: Callable[P, R]) -> Callable[P, R]:
    """`func` run inside matplotlib's ``rc_context(RC)``: figures built and saved in it
    take the fonts and grid above (ticks are drawn at save time, so wrap the saver too)."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with matplotlib.rc_context(RC):
            return func(*args, **kwargs)

    return wrapper


def axis_label(quantity: str, unit: str) -> str:
    """`quantity [unit]` ("-" for a count or ratio): every axis label names its unit."""
    return f"{quantity} [{unit}]"


def _labelled(ax: Axes, label: str) -> bool:
    return label in ax.get_legend_handles_labels()[1]


def once(ax: Axes, label: str) -> str | None:
    """`label` the first time an axes shows it, else None (one legend entry per line kind)."""
    return None if _labelled(ax, label) else label


def hline(ax: Axes, y: float, label: str, kind: str = "limit", ls: str = "--") -> None:
    """A horizontal reference line (a limit, threshold or budget) with a legend entry."""
    ax.axhline(y, color=COLOR[kind], ls=ls, lw=0.9, label=once(ax, label))


def vline(ax: Axes, x: float, label: str, kind: str = "switch", ls: str = "-.") -> None:
    """A vertical event line (a phase switch, a failure) with a legend entry."""
    ax.axvline(x, color=COLOR[kind], ls=ls, lw=0.8, label=once(ax, label))


#: The surface is drawn in view when it lies within this many data spans of the depths
#: plotted; farther, it would flatten them, and its legend entry says how far above it is.
SURFACE_SPANS = 1.0


def surface(ax: Axes) -> None:
    """The sea surface (depth z = 0 m) on a depth (y) axis, labelled: the plant has no free
    surface, so a run above it shows as a line crossing this one. Call after plotting the
    depths; when z = 0 is more than `SURFACE_SPANS` spans above them the axis keeps the
    data's scale and the legend says "sea surface (z = 0) N m above, off scale"."""
    ax.autoscale_view()
    low, high = (float(v) for v in ax.dataLim.intervaly)
    span = max(high - low, 1e-9)
    if (
        not (np.isfinite(low) and np.isfinite(high))
        or min(abs(low), abs(high)) <= (SURFACE_SPANS * span)
        or low <= 0.0 <= high
    ):
        ax.axhline(0.0, color=COLOR["surface"], lw=1.2, label=once(ax, "sea surface (z = 0)"))
        return
    limits = ax.get_ylim()
    text = f"sea surface (z = 0) {min(abs(low), abs(high)):.3g} m above, off scale"
    ax.plot([], [], color=COLOR["surface"], lw=1.2, label=once(ax, text))  # legend entry only
    ax.set_ylim(limits)


@dataclass(frozen=True)
class Outcome:
    """How a run ended: at `t_s` [s], `stage` "docked", "failed" or "ended" (the run
    stopped in another stage), `cause` the failure cause (metrics' ``failure_cause``)."""

    t_s: float
    stage: str
    cause: str | None = None

    @property
    def text(self) -> str:
        """The legend entry: "docked at 412 s", "failed (collision) at 378 s"."""
        what = self.stage if self.cause is None else f"{self.stage} ({self.cause})"
        return f"{what} at {self.t_s:.0f} s"

    @property
    def kind(self) -> str:
        return self.stage if self.stage in ("docked", "failed") else "ended"


def outcome_of(t: np.ndarray, stages: np.ndarray | None, cause: str | None) -> Outcome | None:
    """The `Outcome` of a timeseries (time `t` [s], its ``stage`` names, the metrics'
    failure cause); None without a sample."""
    if len(t) == 0:
        return None
    last = str(stages[-1]) if stages is not None and len(stages) else "ended"
    stage = last if last in ("docked", "failed") else "ended"
    if stage == "docked":
        cause = None
    elif cause is None and stage == "ended":
        cause = "not docked"
    return Outcome(float(t[-1]), stage, cause)


MARKER = {"docked": "*", "failed": "X", "ended": "s"}


def mark_end(ax: Axes, outcome: Outcome | None, y: float | None = None, **kw) -> None:
    """Where the run ended, and why: a marker at (t, `y`) or, without `y`, a vertical
    line, with the cause in the legend."""
    if outcome is None:
        return
    color = kw.pop("color", COLOR[outcome.kind])
    label = kw.pop("label", outcome.text)
    if y is None or not np.isfinite(y):
        ax.axvline(outcome.t_s, color=color, ls=":", lw=1.2, label=once(ax, label))
    else:
        ax.plot([outcome.t_s], [y], MARKER[outcome.kind], color=color, ms=9,
                mec="black", mew=0.5, label=once(ax, label), ls="none", **kw)  # fmt: skip


def legend_of(ax: Axes, prefix: str, **kw) -> None:
    """A legend of only the entries whose label starts with `prefix` (the surface in a
    depth panel whose other lines the top panel's legend names)."""
    pairs = [(h, lb) for h, lb in zip(*ax.get_legend_handles_labels(), strict=True)
             if lb.startswith(prefix)]  # fmt: skip
    if pairs:
        ax.legend(*zip(*pairs, strict=True), **{"loc": "best", **kw})


def legend(ax: Axes, **kw) -> None:
    """A legend with every labelled artist, if there is one; `loc="best"` by default."""
    if ax.get_legend_handles_labels()[1]:
        ax.legend(**{"loc": "best", **kw})


def significant(value: float, digits: int = 4) -> str:
    """`value` to `digits` significant digits, written out (431.1500000000294 -> "431.2",
    1200.0 -> "1200", never "1.2e+03"); integers as integers."""
    return table_number(value, digits)


def table_number(value: float | int | None, digits: int = 3, decimals: int | None = None) -> str:
    """A number in a table at the precision it carries, written out (no exponent): a
    measured or derived figure to `digits` significant digits (0.0001235, 431, 1200); a
    time on the simulation's grid (`decimals`, e.g. 2 for a 0.05 s grid) to that many
    decimals, trailing zeros dropped (431.1500000000294 s -> "431.15", 40.0 -> "40").
    None is "-"; integers and booleans as they are; NaN and infinities as Python says."""
    if value is None:
        return "-"
    if isinstance(value, bool | int | np.integer):
        return str(value)
    value = float(value)
    if not np.isfinite(value):
        return str(value)
    if decimals is not None:
        text = np.format_float_positional(
            round(value, decimals), precision=decimals, unique=True, fractional=True, trim="-"
        )
    else:
        text = np.format_float_positional(
            value, precision=digits, unique=True, fractional=False, trim="-"
        )
    return "0" if text == "-0" else text
