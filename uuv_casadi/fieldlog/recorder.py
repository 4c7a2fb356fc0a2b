"""A run's log as MCAP in ROS 2 message types (`topics.TOPICS`), written as the run flies.

`McapRecorder` is the mission loop's `RunObserver` and takes its timeseries rows: the
sensors at each tick (own navigation, every fix, on the used or the rejected topic), the
DVL current, and per control step the estimate, the command, the reference and the scene.
Rows come in blocks (`LOG_BLOCK`), so topics interleave in the file, each in time order;
the summary's index gives readers time order across them. Needs the `[mcap]` extra.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuv_casadi import __version__
from uuv_casadi.controller.interface import Command, Reference
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.schemas import schema_text
from uuv_casadi.frames import wrap_angle
from uuv_casadi.guidance.pose_filter import FixSource
from uuv_casadi.guidance.sensor_suite import SensorTick
from uuv_casadi.mission.onboard import Onboard
from uuv_casadi.model.layout import ETA, ETA_NAMES, NAVIGATION, NU_NAMES
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario import Scenario

#: `metadata` record of the toolkit's own logs: what the replay needs besides the topics.
METADATA = "uuv_casadi"
#: ENU ("map", viewers' z up) to NED ("earth"): x north = y_ENU, y east = x_ENU, z down.
_MAP_TO_EARTH = {"x": math.sqrt(0.5), "y": math.sqrt(0.5), "z": 0.0, "w": 0.0}
_MISSING = (
    "the MCAP log needs the optional extra: pip install 'uuv_casadi[mcap]' "
    "(the libraries mcap and mcap-ros2-support)"
)


def mcap_available() -> bool:
    """Whether the `[mcap]` extra is installed."""
    try:
        import mcap_ros2.writer  # noqa: F401
    except ImportError:
        return False
    return True


def require_mcap() -> None:
    if not mcap_available():
        raise UserError(_MISSING)


class McapRecorder:
    """Writes one run's `run.mcap`; `close` finishes the file (summary, index, metadata)."""

    def __init__(self, path: Path, scenario: Scenario, controller: str, seed: int) -> None:
        require_mcap()
        from mcap.writer import Writer
        from mcap_ros2._dynamic import serialize_dynamic

        self.path = Path(path)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="ros2", library=f"uuv_casadi {__version__}")
        self._channels: dict[str, int] = {}
        self._encoders: dict[str, Any] = {}
        schemas: dict[str, int] = {}
        for topic in tp.TOPICS:  # every topic declared, also one that stays empty
            name = topic.type
            if name not in schemas:
                text = schema_text(name)
                schemas[name] = self._writer.register_schema(name, "ros2msg", text.encode())
                self._encoders[name] = serialize_dynamic(name, text)[name]
            self._channels[topic.name] = self._writer.register_channel(
                topic.name, "cdr", schemas[name]
            )
        self._stage = self._phase = None
        self.scenario = scenario
        self.counts: dict[str, int] = {}
        layout = control_layout(scenario.vehicle)
        self._dofs = layout.controlled  # the DOF of each command input
        self._outputs = layout.outputs.index(("x", "y", "z"))
        self._thrusters = [f"T{i + 1}" for i in range(len(scenario.vehicle.thrusters.units))]
        self._grid: dict[str, dict[str, float]] = {}
        self._meta = {"toolkit": __version__, "controller": controller, "seed": str(seed)}
        self._scene = self._scene_markers()
        static = m.transform(0, "map", "earth", (0.0, 0.0, 0.0))
        static["transform"]["rotation"] = _MAP_TO_EARTH
        self._write("/tf_static", 0, {"transforms": [static]})

    def _write(self, topic: str, ns: int, message: dict) -> None:
        data = self._encoders[tp.TYPES[topic]](message)
        self._writer.add_message(self._channels[topic], ns, data, ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    # RunObserver
    def started(self, onboard: Onboard) -> None:
        self._navigation(0, onboard.own)
        if onboard.current is not None:  # the estimate's start: the replay's too
            self.current_measured(0.0, onboard.current.estimate)

    def sensed(self, tick: SensorTick, used: Sequence[bool]) -> None:
        ns = m.nanoseconds(tick.t)
        self._navigation(ns, tick.navigation)
        own_psi = float(tick.navigation[NAVIGATION["psi"]])
        for reading, ok in zip(tick.fixes, used, strict=True):
            fix = reading.fix
            usbl = fix.source is FixSource.USBL
            if usbl:
                heading = fix.ship_heading
                topic, detail = (tp.USBL_FIX if ok else tp.USBL_REJECTED), tp.USBL_DETAIL
            else:
                heading = wrap_angle(fix.rel_heading + own_psi)
                topic, detail = (tp.CAMERA_FIX if ok else tp.CAMERA_REJECTED), tp.CAMERA_DETAIL
            sigma = np.broadcast_to(np.asarray(reading.sigma_m, dtype=float), (3,))
            measured = m.nanoseconds(fix.time_measured)
            rel = fix.rel_pos
            self._write(topic, ns, {
                "header": m.header(measured, "uuv_ned"),
                "pose": {
                    "pose": m.pose((rel[0], rel[1], rel[2], 0.0, 0.0, heading)),
                    "covariance": m.covariance([*(sigma**2), 0.0, 0.0, 0.0]),
                },
            })  # fmt: skip
            values = (fix.t, fix.time_measured, fix.confidence)
            self._write(detail, ns, m.floats(values, ("delivered_s", "measured_s", "confidence")))

    def _navigation(self, ns: int, navigation: np.ndarray) -> None:
        eta, nu = navigation[NAVIGATION.eta], navigation[NAVIGATION.nu]
        self._write(tp.NAVIGATION, ns, m.odometry(ns, "earth", "uuv_nav", eta, nu))

    def current_measured(self, t: float, measured: np.ndarray) -> None:
        ns = m.nanoseconds(t)
        self._write(tp.CURRENT, ns, {"header": m.header(ns, "earth"), "vector": m.vector(measured)})

    def decided(self, t: float, rod_tip: np.ndarray, onboard: Onboard) -> None:
        ns = m.nanoseconds(t)
        self._write(tp.ROD_TIP, ns, {"header": m.header(ns, "fork"), "point": m.vector(rod_tip)})
        stage = onboard.machine.stage.value
        if stage != self._stage:  # a state topic: written when it changes
            self._stage = stage
            self._write("/mission/stage", ns, {"data": stage})

    def stepped(self, t: float, command: Command, reference: Reference, onboard: Onboard) -> None:
        ns = m.nanoseconds(t)
        phase, stage = command.phase.value, onboard.machine.stage.value
        self._grid.setdefault(phase, {"dt": command.dt, "horizon": reference.pose.shape[1]})
        tracker = onboard.tracker
        if tracker.initialised:
            f = tracker.filter
            ship = tracker.pose_at(t, float(onboard.own[NAVIGATION["psi"]]))
            variance = np.diag(f.covariance)
            odometry = m.odometry(
                ns, "earth", "mothership_estimate", ship, [*f.velocity, 0.0, 0.0, 0.0],
                [*variance[:3], 0.0, 0.0, 0.0],
            )  # fmt: skip
            self._write("/mothership/estimate", ns, odometry)
            estimate = m.transform(ns, "earth", "mothership_estimate", ship)
            self._write("/tf", ns, {"transforms": [estimate]})
        wrench = np.zeros(6)
        wrench[list(self._dofs)] = command.tau_end
        self._write("/controller/wrench", ns, {
            "header": m.header(ns, "uuv"),
            "wrench": {"force": m.vector(wrench[:3]), "torque": m.vector(wrench[3:])},
        })  # fmt: skip
        slack = float(command.slack.max()) if command.slack.size else 0.0
        values = {
            "ok": str(bool(command.ok)).lower(), "solve_ms": f"{command.solve_ms:.6g}",
            "qp_iterations": f"{command.qp_iterations:g}", "slack": f"{slack:.6g}",
            "residual": f"{command.residual:.6g}", "phase": phase, "stage": stage,
        }  # fmt: skip
        status = {
            "level": 0 if command.ok else 2, "name": "uuv_casadi/controller",
            "message": "ok" if command.ok else "failed", "hardware_id": "",
            "values": [{"key": k, "value": v} for k, v in values.items()],
        }  # fmt: skip
        self._write(tp.DIAGNOSTICS, ns, {"header": m.header(ns, ""), "status": [status]})
        if phase != self._phase:
            self._phase = phase
            self._write("/mission/phase", ns, {"data": phase})
        pose = reference.pose
        steps = t + command.dt * np.arange(1, pose.shape[1] + 1)
        eta = np.zeros(6)
        poses = []
        names = control_layout(self.scenario.vehicle).outputs.names
        for k in range(pose.shape[1]):
            for i, name in enumerate(names):
                eta[ETA[name]] = pose[i, k]
            poses.append(
                {"header": m.header(m.nanoseconds(steps[k]), "earth"), "pose": m.pose(eta)}
            )
        self._write("/controller/reference", ns, {"header": m.header(ns, "earth"), "poses": poses})
        predicted = command.y_pred[self._outputs].T
        line = m.marker(ns, "earth", "predicted", 4, (0.0,) * 6, (0.05, 0, 0), (0.2, 0.6, 1.0, 1.0),
                        [p for p in predicted if np.isfinite(p).all()])  # fmt: skip
        scene = [line]
        if self._scene:  # the bodies once, frame-locked for the whole log
            scene, self._scene = [*self._scene, line], []
        self._write("/scene/markers", ns, {"markers": scene})

    def row(self, row: dict) -> None:
        """One timeseries row (`simulation.log.columns`): the truth, the thrust, contact."""
        ns = m.nanoseconds(row["t"])
        eta = [row[n] for n in ETA_NAMES]
        nu = [row[n] for n in NU_NAMES]
        self._write("/uuv/odometry/truth", ns, m.odometry(ns, "earth", "uuv", eta, nu))
        ship = (row["ms_x"], row["ms_y"], row["ms_z"], 0.0, 0.0, row["ms_psi"])
        self._write(
            "/mothership/pose/truth", ns, {"header": m.header(ns, "earth"), "pose": m.pose(ship)}
        )
        thrust = [row[n] for n in self._thrusters]
        self._write("/uuv/thrusters", ns, m.floats(thrust, self._thrusters))
        nav = [row[f"est_{n}"] for n in ETA_NAMES]
        frames = [
            m.transform(ns, "earth", "uuv", eta),
            m.transform(ns, "earth", "mothership", ship),
            m.transform(ns, "earth", "uuv_nav", nav),
            m.transform(ns, "earth", "uuv_ned", nav[:3]),
        ]
        self._write("/tf", ns, {"transforms": frames})

    def _scene_markers(self) -> list[dict]:
        """Hulls, fork, light array and rod tip, each fixed in its body's frame."""
        ship, vehicle = self.scenario.mothership, self.scenario.vehicle
        body = vehicle.rigid_body
        along_x = (0.0, math.pi / 2, 0.0)  # a cylinder's axis is its z: turned onto x
        fork = ship.fork.position_m
        return [
            m.marker(0, "mothership", "hull", 3, (0, 0, 0, *along_x),
                     (ship.diameter_m, ship.diameter_m, ship.length_m), (0.6, 0.6, 0.6, 0.8)),
            m.marker(0, "mothership", "fork", 1, (*fork, 0, 0, 0),
                     (0.3, 0.6, ship.fork.entry_height_m), (1.0, 0.5, 0.0, 1.0)),
            m.marker(0, "mothership", "light_array", 2, (*ship.light_array_m, 0, 0, 0),
                     (0.2, 0.2, 0.2), (1.0, 1.0, 0.2, 1.0)),
            m.marker(0, "uuv", "hull", 3, (0, 0, 0, *along_x),
                     (body.diameter_m, body.diameter_m, body.length_m), (0.9, 0.8, 0.1, 0.9)),
            m.marker(0, "uuv", "rod_tip", 2, (*vehicle.docking.rod_tip_m, 0, 0, 0),
                     (0.1, 0.1, 0.1), (1.0, 0.1, 0.1, 1.0)),
        ]  # fmt: skip

    def close(self) -> None:
        """Finish the file: the metadata the replay reads, then summary and index."""
        self._meta["grid"] = json.dumps(self._grid)
        self._writer.add_metadata(METADATA, self._meta)
        self._writer.finish()
        self._file.close()
