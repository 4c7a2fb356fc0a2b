"""The settings a scenario leaves to its vehicle, resolved, for `uuv-casadi check`.

A setting such as ``controllers.pid.max_force: vehicle`` is computed from the vehicle file
when the controller is built; `derived_values` computes the same numbers so that `check`
prints them (`resolved.resolved_lines`, marked `resolved.DERIVED_MARK`). Each entry of
`DERIVED` is one dotted key path and a function of the loaded scenario that returns the
value (None when the file does not ask for it): adding a derived setting is one line.
A key that names no setting is printed at the end of its parent's block.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from uuv_casadi.controller.pid import AXES
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.weights import WeightRule
from uuv_casadi.model.derived import max_generalised_force
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario.resolved import plain
from uuv_casadi.scenario.settings import Scenario

Derivation = Callable[[Scenario], Any | None]


def _pid_max_force(scenario: Scenario) -> tuple[float, ...] | None:
    """The PID's force limits [N, N m] when `max_force: vehicle`: the vehicle's largest
    generalised force per commanded DOF (`model.derived.max_generalised_force`)."""
    pid = scenario.settings.controllers.pid
    if pid.max_force != "vehicle":
        return None
    limits = pid.for_vehicle(scenario.vehicle).max_force
    assert isinstance(limits, tuple)
    return limits


def _pid_gains(axis: str) -> Derivation:
    """The PID's gains of `axis` when stated (or left) as `vehicle`: `derived_gains`."""

    def derive(scenario: Scenario) -> str | None:
        pid = scenario.settings.controllers.pid
        if getattr(pid, axis) != "vehicle":
            return None
        gains = getattr(pid.for_vehicle(scenario.vehicle), axis)
        if gains == "vehicle":  # a DOF the vehicle does not command: no loop
            return None
        return f"{{p: {gains.p:.4g}, i: {gains.i:.4g}, d: {gains.d:.4g}}}"

    return derive


def _weights(phase: Phase) -> Derivation:
    """The numbers a phase's Bryson weights resolve to (`formulation.weights`), with the
    move per input that costs 1 [N, N m]."""

    def derive(scenario: Scenario) -> str | None:
        spec = scenario.mpc.phases.get(phase)
        if spec is None or spec.weights.kind is not WeightRule.BRYSON:
            return None  # raw weights are the file's own numbers
        authority = list(max_generalised_force(scenario.vehicle).values())
        resolved = spec.resolved_weights(control_layout(scenario.vehicle), authority)
        digits = ", ".join
        return (
            f"{{outputs: [{digits(f'{w:.4g}' for w in resolved.outputs)}], "
            f"moves: [{digits(f'{w:.4g}' for w in resolved.moves)}]}}  "
            f"# cost 1 at moves of [{digits(f'{a:.3g}' for a in resolved.acceptable_moves())}]"
            " N, N m"
        )

    return derive


#: Dotted key path -> how its value follows from the scenario and its vehicle.
DERIVED: Mapping[str, Derivation] = {
    "controllers.pid.max_force": _pid_max_force,
    **{f"controllers.pid.{axis}": _pid_gains(axis) for axis in AXES},
    **{f"mpc.phases.{p.value}.weights.resolved": _weights(p) for p in Phase},
}


def derived_values(scenario: Scenario) -> dict[str, str]:
    """The text of every `DERIVED` value the scenario asks for, by dotted key path."""
    values = {key: derive(scenario) for key, derive in DERIVED.items()}
    return {
        key: value if isinstance(value, str) else plain(value)
        for key, value in values.items()
        if value is not None
    }
