"""The replay's figure: the tracked mother ship, the fixes used and rejected, the stage."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def plot_replay(
    rows: Sequence[dict[str, Any]], fixes: Sequence[dict[str, Any]], out_dir: Path
) -> Path:
    """replay.png: the estimated ship position [m] over time with each fix's delivery
    (used / rejected, per sensor), and the mission stage."""
    t = np.array([r["t"] for r in rows])
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for ax, axis in zip(axes[:3], ("x", "y", "z"), strict=True):
        ax.plot(t, [r[f"est_ms_{axis}"] for r in rows], label="estimate")
        ax.set_ylabel(f"ship {axis} [m]")
    for source, marker in (("usbl", "o"), ("optical", ".")):
        for used, color in ((True, "tab:green"), (False, "tab:red")):
            times = [f["t"] for f in fixes if f["source"] == source and f["used"] is used]
            if times:
                label = f"{source} {'used' if used else 'rejected'}"
                axes[0].plot(times, np.zeros(len(times)) + axes[0].get_ylim()[0], marker,
                             color=color, label=label, linestyle="none")  # fmt: skip
    axes[0].legend(loc="best", fontsize="small")
    stages = [r["stage"] for r in rows]
    names = list(dict.fromkeys(stages))
    axes[3].step(t, [names.index(s) for s in stages], where="post")
    axes[3].set_yticks(range(len(names)), names)
    axes[3].set_xlabel("t [s]")
    fig.tight_layout()
    path = Path(out_dir) / "replay.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
