"""What `uuv-casadi identify` writes: IDENTIFIED.yaml, identify.md/json and identify.png.

The prediction errors are measured on a held-out last part of the log (`HELD_OUT`, not
used by the fit): one-step (from each logged state over one thrust sample, the logged
thrust held) and open-loop (from the held-out part's first state over all of it), of the
body velocities, for the prior vehicle and for the identified one. The simulation is the
plant's nonlinear model (`dynamics.vehicle_rhs`) by RK4, one CasADi Function mapped over
the samples (one-step) or accumulated over them (open loop).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from uuv_casadi.identification.equation_error import Fit, with_values
from uuv_casadi.identification.samples import Samples
from uuv_casadi.model.dynamics import vehicle_rhs
from uuv_casadi.model.layout import NU_NAMES
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.thrusters import allocation_matrix
from uuv_casadi.yaml_lines import (
    LineEdit,
    NotLineBased,
    apply_edits,
    block_mapping,
    block_root,
    has_key,
    pair_span,
)

#: Share of the log (its end) held out of the fit for the prediction errors.
HELD_OUT = 0.2
#: RK4 sub-steps per thrust sample in the predictions.
SUBSTEPS = 5


def split(samples: Samples) -> tuple[Samples, Samples]:
    """(fit part, held-out last `HELD_OUT` of the samples)."""
    cut = round(samples.t.size * (1 - HELD_OUT))
    return samples.part(slice(0, cut)), samples.part(slice(cut, None))


def _step(vehicle: VehicleParams) -> ca.Function:
    x, tau, cur, h = ca.SX.sym("x", 12), ca.SX.sym("tau", 6), ca.SX.sym("c", 3), ca.SX.sym("h")
    f = ca.Function("f", [x, tau, cur], [vehicle_rhs(vehicle, x, tau, cur)])
    dt, y = h / SUBSTEPS, x
    for _ in range(SUBSTEPS):
        k1 = f(y, tau, cur)
        k2 = f(y + dt / 2 * k1, tau, cur)
        k3 = f(y + dt / 2 * k2, tau, cur)
        k4 = f(y + dt * k3, tau, cur)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("identify_step", [x, tau, cur, h], [y])


@dataclass(frozen=True)
class Prediction:
    """Velocity predictions on the held-out samples: one-step and open-loop (N x 6)."""

    one_step: np.ndarray
    open_loop: np.ndarray

    def rms(self, logged: np.ndarray) -> dict[str, dict[str, float]]:
        return {
            kind: dict(zip(NU_NAMES, np.sqrt(np.mean((pred - logged[1:]) ** 2, axis=0)).tolist(),
                           strict=True))
            for kind, pred in (("one_step", self.one_step[1:]), ("open_loop", self.open_loop[1:]))
        }  # fmt: skip


def predict(vehicle: VehicleParams, held: Samples) -> Prediction:
    """`vehicle`'s one-step and open-loop velocity predictions over `held`."""
    n = held.t.size - 1
    step = _step(vehicle)
    x = np.vstack([held.nu.T, held.eta.T])
    tau = allocation_matrix(vehicle.thrusters) @ held.thrust.T
    h = np.diff(held.t)[None, :]
    one = np.array(step.map(n)(x[:, :-1], tau[:, :-1], held.current[:-1].T, h))
    opened = np.array(step.mapaccum(n)(x[:, 0], tau[:, :-1], held.current[:-1].T, h))
    first = held.nu[:1]
    return Prediction(np.vstack([first, one[:6].T]), np.vstack([first, opened[:6].T]))


def _cb_edits(root, lines: list[str], fit: Fit, cb: list[int], vehicle: VehicleParams):
    """The CB as identified: `cb_m` replaced, or (a file with the metacentric shorthand)
    stated in place of `gm_longitudinal_m`, `gm_transverse_m` removed."""
    moved = with_values(vehicle, [fit.parameters[i] for i in cb], [fit.estimate[i] for i in cb])
    point = ", ".join(f"{v:.5g}" for v in moved.hydrostatics.cb_m)
    offsets = ", ".join(
        f"{fit.parameters[i].key[10]} {fit.estimate[i]:+.4g} +-{fit.ci95[i]:.2g}" for i in cb
    )
    mapping = block_mapping(root, ("hydrostatics",))
    replaced = "cb_m" if has_key(mapping, "cb_m") else "gm_longitudinal_m"
    start, end = pair_span(mapping, replaced, lines)
    indent = lines[start][: len(lines[start]) - len(lines[start].lstrip())]
    text = f"{indent}cb_m: [{point}]   # identified: moved by {offsets} m (95 %)\n"
    edits = [LineEdit(start, end, (text,))]
    if replaced != "cb_m" and has_key(mapping, "gm_transverse_m"):
        edits.append(LineEdit(*pair_span(mapping, "gm_transverse_m", lines), ()))
    return edits


def identified_yaml(text: str, fit: Fit, vehicle: VehicleParams | None = None) -> str:
    """The vehicle file's text with each identified value replaced and commented with its
    interval (the others as they were; a CB offset needs `vehicle`, the file's as loaded);
    ``schema: 2`` stated. Raises `NotLineBased` when a section is not a block mapping."""
    lines = text.splitlines(keepends=True)
    root = block_root(text)
    edits = []
    cb = [i for i, p in enumerate(fit.parameters) if p.group == "cb_offset" and fit.identified[i]]
    if cb and vehicle is not None:
        edits += _cb_edits(root, lines, fit, cb, vehicle)
    for i, p in enumerate(fit.parameters):
        if not fit.identified[i] or p.group == "cb_offset":
            continue
        mapping = block_mapping(root, (p.section,))
        start, end = pair_span(mapping, p.key, lines)
        indent = lines[start][: len(lines[start]) - len(lines[start].lstrip())]
        edits.append(LineEdit(start, end, (
            f"{indent}{p.key}: {fit.estimate[i]:.6g}   # identified: +-{fit.ci95[i]:.3g} (95 %), "
            f"prior {fit.prior[i]:.6g}\n",
        )))  # fmt: skip
    out = apply_edits(lines, edits)
    if not any(line.startswith("schema:") for line in out.splitlines()):
        out = "schema: 2\n" + out
    return out if out.endswith("\n") else out + "\n"


def write_report(
    out: Path,
    vehicle_path: Path,
    prior: VehicleParams,
    fit: Fit,
    held: Samples,
    log: Path,
) -> dict:
    """Write the four files into `out`; returns identify.json's content."""
    out.mkdir(parents=True, exist_ok=True)
    try:
        text = identified_yaml(vehicle_path.read_text(encoding="utf-8"), fit, prior)
    except NotLineBased:
        from uuv_casadi.errors import UserError

        raise UserError(f"{vehicle_path}: a section identified is not a block mapping") from None
    (out / "IDENTIFIED.yaml").write_text(text, encoding="utf-8")
    identified = with_values(prior, fit.parameters, fit.estimate)
    before, after = predict(prior, held), predict(identified, held)
    record = {
        "log": str(log),
        "vehicle": str(vehicle_path),
        "method": fit.method,
        "output_error": None
        if fit.refined is None
        else {
            "status": fit.refined.status,
            "segments": fit.refined.segments,
            "rows": fit.refined.rows,
            "cost_start": fit.refined.cost_start,
            "cost": fit.refined.cost,
        },
        "rows": fit.rows,
        "held_out_s": [float(held.t[0]), float(held.t[-1])],
        "parameters": [
            {
                "name": f"{p.section}.{p.key}",
                "prior": float(fit.prior[i]),
                "estimate": float(fit.estimate[i]),
                "ci95": None if np.isnan(fit.ci95[i]) else float(fit.ci95[i]),
                "identified": bool(fit.identified[i]),
            }
            for i, p in enumerate(fit.parameters)
        ],
        "warnings": list(fit.warnings),
        "singular_values": fit.singular_values.tolist(),
        "prediction_rms": {"prior": before.rms(held.nu), "identified": after.rms(held.nu)},
    }
    (out / "identify.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    (out / "identify.md").write_text(_markdown(record), encoding="utf-8")
    _figure(out / "identify.png", held, before, after)
    return record


def _markdown(record: dict) -> str:
    lines = [
        "# Identified from a log", "",
        f"Log `{record['log']}`, prior `{record['vehicle']}`; {record['method']}, "
        f"{record['rows']} equation rows; held out: t = {record['held_out_s'][0]:.1f} to "
        f"{record['held_out_s'][1]:.1f} s.", "",
        "| parameter | prior | estimate | 95 % interval |", "| --- | --- | --- | --- |",
    ]  # fmt: skip
    for p in record["parameters"]:
        ci = f"+-{p['ci95']:.3g}" if p["identified"] else "not identified (prior kept)"
        lines.append(f"| {p['name']} | {p['prior']:.6g} | {p['estimate']:.6g} | {ci} |")
    lines += ["", "## Warnings", ""] + [f"- {w}" for w in record["warnings"] or ["none"]]
    lines += ["", "## Held-out velocity prediction error (RMS)", "",
              "| model | kind | " + " | ".join(NU_NAMES) + " |",
              "| --- | --- |" + " --- |" * len(NU_NAMES)]  # fmt: skip
    for model, kinds in record["prediction_rms"].items():
        for kind, rms in kinds.items():
            lines.append(
                f"| {model} | {kind} | " + " | ".join(f"{v:.3g}" for v in rms.values()) + " |"
            )
    return "\n".join(lines) + "\n"


def _figure(path: Path, held: Samples, before: Prediction, after: Prediction) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 8), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True).T.ravel()
    for i, (ax, name) in enumerate(zip(axes, NU_NAMES, strict=True)):
        ax.plot(held.t, held.nu[:, i], "k", lw=1.5, label="logged")
        ax.plot(held.t, before.open_loop[:, i], "C3--", lw=1, label="prior (open loop)")
        ax.plot(held.t, after.open_loop[:, i], "C0", lw=1, label="identified (open loop)")
        ax.set_ylabel(f"{name} [{'m/s' if i < 3 else 'rad/s'}]")
    axes[2].set_xlabel("t [s]")
    axes[5].set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    fig.suptitle("Held-out velocity prediction: prior vs identified vs logged")
    fig.savefig(path, dpi=110)
