"""`uuv-casadi identify`: read the log, fit on its first part, report on the held-out rest."""

from __future__ import annotations

from pathlib import Path

from uuv_casadi.errors import UserError
from uuv_casadi.identification.equation_error import fit, parameters_of, parse_groups
from uuv_casadi.identification.output_error import refine
from uuv_casadi.identification.report import split, write_report
from uuv_casadi.identification.samples import THRUST_TOPIC, read_samples
from uuv_casadi.model.vehicle import load_vehicle


def identify(
    log: Path | str,
    vehicle_path: Path | str,
    out: Path | str,
    params: str | None = None,
    topics: Path | str | None = None,
    thrust_topic: str = THRUST_TOPIC,
) -> dict:
    """Identify `params` (comma-separated groups) of the vehicle at `vehicle_path` (the
    prior) from `log`; writes IDENTIFIED.yaml, identify.md/json/png into `out` and returns
    identify.json's content. Bad input: `UserError`, one line."""
    log, vehicle_path = Path(log), Path(vehicle_path)
    groups = parse_groups(params)
    if not log.is_file():
        raise UserError(f"{log}: no such log file")
    if not vehicle_path.is_file():
        raise UserError(f"{vehicle_path}: no such vehicle file")
    prior = load_vehicle(vehicle_path)
    parameters = parameters_of(prior, groups, str(vehicle_path))
    topic_map = None
    if topics is not None:
        from uuv_casadi.fieldlog.topics import load_topic_map

        topic_map = load_topic_map(topics)
    samples = read_samples(log, len(prior.thrusters.units), topic_map, thrust_topic)
    fitted, held = split(samples)
    result = fit(prior, parameters, fitted, refine=refine)
    return write_report(Path(out), vehicle_path, prior, result, held, log)
