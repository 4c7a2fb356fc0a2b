"""The MCAP file of a run: what `recorder.McapRecorder` collects, turned into ROS 2 messages
(`topics.TOPICS`) and written. Runs in a second process when it can (`serve`), so a run
pays for handing its values over, not for encoding them.

Fixed-shape messages are encoded from `encoding.Template`s (made once per shape); the few
with free text (diagnostics, stage and phase names, the first scene) by the library.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.encoding import Template
from uuv_casadi.fieldlog.schemas import schema_text
from uuv_casadi.frames import quaternion

#: ENU ("map", viewers' z up) to NED ("earth"): x north = y_ENU, y east = x_ENU, z down.
_MAP_TO_EARTH = {"x": math.sqrt(0.5), "y": math.sqrt(0.5), "z": 0.0, "w": 0.0}


def _stamp(s: Sequence[tuple[int, int]], k: int) -> dict:
    return {"sec": s[k][0], "nanosec": s[k][1]}


def _head(s, k: int, frame: str) -> dict:
    return {"stamp": _stamp(s, k), "frame_id": frame}


def _xyz(f, i: int) -> dict:
    return {"x": f[i], "y": f[i + 1], "z": f[i + 2]}


def _pose(f, i: int) -> dict:
    return {"position": _xyz(f, i), "orientation": {**_xyz(f, i + 3), "w": f[i + 6]}}


def _cov(f=None, i: int = 0) -> list:
    out = [0.0] * 36
    if f is not None:
        out[0], out[7], out[14] = f[i], f[i + 1], f[i + 2]
    return out


def _eta7(eta: Sequence[float]) -> list[float]:
    """[x, y, z, qx, qy, qz, qw] of eta = [x, y, z, phi, theta, psi]."""
    return [eta[0], eta[1], eta[2], *quaternion(eta[3], eta[4], eta[5])]


class LogWriter:
    """Writes one log: `take` each collected item in order, then `finish`."""

    def __init__(self, plan: dict[str, Any]) -> None:
        from mcap.writer import Writer
        from mcap_ros2._dynamic import serialize_dynamic

        self.plan = plan
        self._file = open(plan["path"], "wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="ros2", library=f"uuv_casadi {plan['meta']['toolkit']}")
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
        self.counts: dict[str, int] = {}
        self._templates: dict[tuple, Template] = {}
        self._scene: list[dict] | None = plan["scene"]
        static = m.transform(0, "map", "earth", (0.0, 0.0, 0.0))
        static["transform"]["rotation"] = _MAP_TO_EARTH
        self._library("/tf_static", 0, {"transforms": [static]})

    def _add(self, topic: str, ns: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], ns, data, ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _library(self, topic: str, ns: int, message: dict) -> None:
        self._add(topic, ns, self._encoders[tp.TYPES[topic]](message))

    def _template(self, key: tuple, topic: str, build, n_floats: int, n_stamps: int) -> Template:
        template = self._templates.get(key)
        if template is None:
            encode = self._encoders[tp.TYPES[topic]]
            template = self._templates[key] = Template(encode, build, n_floats, n_stamps)
        return template

    def _odometry(self, topic: str, ns: int, frame: str, child: str, floats: list, cov: bool):
        """Odometry: pose (7), twist (6) and, with `cov`, the position variance (3)."""

        def build(f, s):
            return {
                "header": _head(s, 0, frame), "child_frame_id": child,
                "pose": {"pose": _pose(f, 0), "covariance": _cov(f, 13) if cov else _cov()},
                "twist": {"twist": {"linear": _xyz(f, 7), "angular": _xyz(f, 10)},
                          "covariance": _cov()},
            }  # fmt: skip

        template = self._template(("odometry", topic), topic, build, 16 if cov else 13, 1)
        self._add(topic, ns, template(floats, (ns,)))

    def take(self, item: tuple) -> None:
        getattr(self, "_" + item[0])(*item[1:])

    def _nav(self, ns: int, nav: list[float]) -> None:
        self._odometry(tp.NAVIGATION, ns, "earth", "uuv_nav", _eta7(nav[:6]) + nav[6:12], False)

    def _fix(self, ns, usbl, used, measured_ns, rel, heading, sigma, detail) -> None:
        if usbl:
            topic, detail_topic = (tp.USBL_FIX if used else tp.USBL_REJECTED), tp.USBL_DETAIL
        else:
            topic, detail_topic = (tp.CAMERA_FIX if used else tp.CAMERA_REJECTED), tp.CAMERA_DETAIL

        def build(f, s):
            return {"header": _head(s, 0, "uuv_ned"),
                    "pose": {"pose": _pose(f, 0), "covariance": _cov(f, 7)}}  # fmt: skip

        floats = [*rel, *quaternion(0.0, 0.0, heading), *(v * v for v in sigma)]
        self._add(topic, ns, self._template(("fix",), topic, build, 10, 1)(floats, (measured_ns,)))
        labels = ("delivered_s", "measured_s", "confidence")
        floats_of = self._template(
            ("detail",), detail_topic, lambda f, s: m.floats(f, labels), 3, 0
        )
        self._add(detail_topic, ns, floats_of(detail))

    def _stamped_vector(self, topic: str, ns: int, frame: str, field: str, v) -> None:
        def build(f, s):
            return {"header": _head(s, 0, frame), field: _xyz(f, 0)}

        self._add(topic, ns, self._template(("v3", topic), topic, build, 3, 1)(v, (ns,)))

    def _current(self, ns: int, measured: list[float]) -> None:
        self._stamped_vector(tp.CURRENT, ns, "earth", "vector", measured)

    def _decided(self, ns: int, rod_tip: list[float], stage: str | None) -> None:
        self._stamped_vector(tp.ROD_TIP, ns, "fork", "point", rod_tip)
        if stage is not None:
            self._library("/mission/stage", ns, {"data": stage})

    def _stepped(self, ns, dt, phase_change, status, tau, pose, y_pred, ship) -> None:
        """One control step: the estimate, command, status, reference and prediction
        (tau, pose and y_pred as the controller has them: its inputs and outputs)."""
        if ship is not None:  # (eta, velocity, position variance)
            eta, velocity, variance = (v.tolist() for v in ship)
            floats = _eta7(eta) + velocity + [0.0, 0.0, 0.0] + variance
            self._odometry("/mothership/estimate", ns, "earth", "mothership_estimate", floats, True)
            self._transforms(ns, [("mothership_estimate", _eta7(eta))])
        wrench = [0.0] * 6
        for dof, value in zip(self.plan["dofs"], tau.tolist(), strict=True):
            wrench[dof] = value
        ok, solve_ms, iterations, slack, residual, phase, stage = status
        values = {
            "ok": str(ok).lower(), "solve_ms": f"{solve_ms:.6g}",
            "qp_iterations": f"{iterations:g}", "slack": f"{slack:.6g}",
            "residual": f"{residual:.6g}", "phase": phase, "stage": stage,
        }  # fmt: skip
        in_eta = self.plan["outputs_in_eta"]
        reference = []
        for column in pose.T.tolist():
            eta = [0.0] * 6
            for i, value in zip(in_eta, column, strict=True):
                eta[i] = value
            reference.append(eta)
        predicted = y_pred[self.plan["xyz_in_outputs"]].T.tolist()

        def build_wrench(f, s):
            return {"header": _head(s, 0, "uuv"),
                    "wrench": {"force": _xyz(f, 0), "torque": _xyz(f, 3)}}  # fmt: skip

        topic = "/controller/wrench"
        self._add(topic, ns, self._template(("wrench",), topic, build_wrench, 6, 1)(wrench, (ns,)))
        status = {
            "level": 0 if ok else 2, "name": "uuv_casadi/controller",
            "message": "ok" if ok else "failed", "hardware_id": "",
            "values": [{"key": k, "value": v} for k, v in values.items()],
        }  # fmt: skip
        self._library(tp.DIAGNOSTICS, ns, {"header": m.header(ns, ""), "status": [status]})
        if phase_change is not None:
            self._library("/mission/phase", ns, {"data": phase_change})
        n = len(reference)  # the horizon: Np poses, each eta

        def build_path(f, s):
            poses = [{"header": _head(s, k + 1, "earth"), "pose": _pose(f, 7 * k)}
                     for k in range(n)]  # fmt: skip
            return {"header": _head(s, 0, "earth"), "poses": poses}

        topic = "/controller/reference"
        path = self._template(("path", n), topic, build_path, 7 * n, n + 1)
        floats = [v for eta in reference for v in _eta7(eta)]
        stamps = [ns] + [m.nanoseconds(ns / 1e9 + dt * (k + 1)) for k in range(n)]
        self._add(topic, ns, path(floats, stamps))
        self._markers(ns, predicted)

    def _markers(self, ns: int, predicted: list[list[float]]) -> None:
        topic = "/scene/markers"
        finite = all(math.isfinite(v) for p in predicted for v in p)
        line = m.marker(ns, "earth", "predicted", 4, (0.0,) * 6, (0.05, 0, 0), (0.2, 0.6, 1, 1),
                        predicted if finite else [])  # fmt: skip
        if self._scene is not None or not finite:  # the bodies once, frame-locked
            scene, self._scene = [*(self._scene or []), line], None
            self._library(topic, ns, {"markers": scene})
            return
        n = len(predicted)

        def build(f, s):
            points = [_xyz(f, 3 * k) for k in range(n)]
            one = m.marker(0, "earth", "predicted", 4, (0.0,) * 6, (0.05, 0, 0),
                           (0.2, 0.6, 1, 1), ())  # fmt: skip
            one["header"]["stamp"], one["points"] = _stamp(s, 0), points
            return {"markers": [one]}

        template = self._template(("predicted", n), topic, build, 3 * n, 1)
        self._add(topic, ns, template([v for p in predicted for v in p], (ns,)))

    def _transforms(self, ns: int, frames: list[tuple[str, list[float]]]) -> None:
        children = tuple(child for child, _ in frames)

        def build(f, s):
            return {"transforms": [
                {"header": _head(s, k, "earth"), "child_frame_id": child,
                 "transform": {"translation": _xyz(f, 7 * k),
                               "rotation": {**_xyz(f, 7 * k + 3), "w": f[7 * k + 6]}}}
                for k, child in enumerate(children)
            ]}  # fmt: skip

        template = self._template(("tf", children), "/tf", build, 7 * len(frames), len(frames))
        self._add("/tf", ns, template([v for _, x in frames for v in x], (ns,) * len(frames)))

    def _rows(self, table) -> None:
        """Timeseries rows [t, eta, nu, ship x y z psi, thrust, navigation eta] (n x cols)."""
        n = len(self.plan["thrusters"])
        for row in table.tolist():
            ship = [row[13], row[14], row[15], 0.0, 0.0, row[16]]
            thrust, nav = row[17 : 17 + n], row[17 + n : 23 + n]
            self._row(m.nanoseconds(row[0]), row[1:7], row[7:13], ship, thrust, nav)

    def _row(self, ns: int, eta, nu, ship, thrust, nav) -> None:
        self._odometry("/uuv/odometry/truth", ns, "earth", "uuv", _eta7(eta) + nu, False)

        def build_pose(f, s):
            return {"header": _head(s, 0, "earth"), "pose": _pose(f, 0)}

        topic = "/mothership/pose/truth"
        ship7 = _eta7(ship)
        self._add(topic, ns, self._template(("pose", topic), topic, build_pose, 7, 1)(ship7, (ns,)))
        labels = self.plan["thrusters"]
        topic = "/uuv/thrusters"
        floats_of = self._template(
            ("thrust",), topic, lambda f, s: m.floats(f, labels), len(labels), 0
        )
        self._add(topic, ns, floats_of(thrust))
        level = [*nav[:3], 0.0, 0.0, 0.0, 1.0]
        frames = [("uuv", _eta7(eta)), ("mothership", ship7), ("uuv_nav", _eta7(nav)),
                  ("uuv_ned", level)]  # fmt: skip
        self._transforms(ns, frames)

    def finish(self, grid: dict) -> dict[str, int]:
        """Close the file (the metadata the replay reads, summary, index); the counts."""
        import json

        meta = {**self.plan["meta"], "grid": json.dumps(grid)}
        self._writer.add_metadata("uuv_casadi", meta)
        self._writer.finish()
        self._file.close()
        return self.counts


def serve(stream, out) -> None:
    """A writer process: pickled frames from the binary `stream` (the plan, then batches of
    items, then {"grid": ...}); prints one JSON line to `out`: {"counts": ...} or
    {"error": one line}."""
    import json
    import pickle

    try:
        writer = LogWriter(pickle.load(stream))
        while True:
            batch = pickle.load(stream)
            if isinstance(batch, dict):  # the end: the grid the run was flown on
                break
            for item in batch:
                writer.take(item)
        print(json.dumps({"counts": writer.finish(batch["grid"])}), file=out, flush=True)
    except Exception as exc:
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), file=out, flush=True)


if __name__ == "__main__":
    import sys

    serve(sys.stdin.buffer, sys.stdout)
