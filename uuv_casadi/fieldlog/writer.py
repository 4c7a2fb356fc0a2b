"""The MCAP file of a run: what `recorder.McapRecorder` collects, turned into ROS 2 messages
(`topics.TOPICS`) and written. Runs in a second process when it can (`serve`), so a run
pays for handing its values over, not for encoding them.

Fixed-shape messages are encoded from `encoding.Template`s (made once per shape); the few
with free text (diagnostics, stage and phase names, the first scene) by the library.

Every stamp and log time is the run's time [ns] after the plan's ``epoch_ns`` (0: the
simulated clock from 1970-01-01, as before; `--start-time` sets it, so a log lines up with
real bags); the fix details' times stay seconds of the run (the replay's clock).

The file is begun at once: header, every schema and channel, `/tf_static` and the
`uuv_casadi` metadata are on disk before the run's first step, and the metadata is written
again, with the flown grid, when the file is finished. The process ignores Ctrl-C and
finishes the file when its input ends, however it ends (the run done, interrupted or
killed): an interrupted run's log always has its footer, with the steps handed over.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.encoding import Template
from uuv_casadi.fieldlog.schemas import schema_text
from uuv_casadi.frames import quaternion
from uuv_casadi.safe_files import open_for_write

#: `metadata` record of the toolkit's own logs: what the replay needs besides the topics.
METADATA = "uuv_casadi"
#: ENU ("map", viewers' z up) to NED ("earth"): x north = y_ENU, y east = x_ENU, z down.
_MAP_TO_EARTH = {"x": math.sqrt(0.5), "y": math.sqrt(0.5), "z": 0.0, "w": 0.0}
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
#: FLU (REP-103 base_link: x forward, y left, z up) to FRD (body: z down): 180 deg about x.
_FLU_TO_FRD = {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0}
_ENU_NED = np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0])  # [x, y, z, w], as above
_FRD_FLU = np.array([1.0, 0.0, 0.0, 0.0])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a b of quaternions [x, y, z, w] (rows, or one broadcast)."""
    ax, ay, az, aw = np.moveaxis(np.broadcast_to(a, np.broadcast_shapes(a.shape, b.shape)), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.broadcast_to(b, np.broadcast_shapes(a.shape, b.shape)), -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)  # fmt: skip


def rep105_poses(ned7: np.ndarray) -> np.ndarray:
    """REP-103/105 poses [x, y, z, qx, qy, qz, qw] (ENU position, FLU body) of NED poses
    of an FRD body (rows of [x, y, z, qx, qy, qz, qw]): the `odom -> base_link` transform
    of a navigated pose, `odom` coinciding with `map` (ENU)."""
    ned7 = np.atleast_2d(np.asarray(ned7, dtype=float))
    position = np.column_stack([ned7[:, 1], ned7[:, 0], -ned7[:, 2]])
    q = _quat_mul(_quat_mul(_ENU_NED, ned7[:, 3:7]), _FRD_FLU)
    return np.column_stack([position, q])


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
    return [eta[0], eta[1], eta[2], *(float(q) for q in quaternion(eta[3], eta[4], eta[5]))]


def _poses7(etas: np.ndarray) -> np.ndarray:
    """[x, y, z, qx, qy, qz, qw] per row of etas (n x 6), in one numpy pass."""
    q = quaternion(etas[:, 3], etas[:, 4], etas[:, 5])
    return np.column_stack([etas[:, :3], *q])


def declare(writer, topics: dict[str, str]) -> tuple[dict[str, int], dict[str, Any]]:
    """Declare `topics` (name -> ROS 2 type) on a started `mcap.writer.Writer`: each type's
    schema once, each topic's channel (also one that stays empty). Returns (channel ids by
    topic, the library's encoder by type)."""
    from mcap_ros2._dynamic import serialize_dynamic

    channels: dict[str, int] = {}
    encoders: dict[str, Any] = {}
    schemas: dict[str, int] = {}
    for topic, name in topics.items():
        if name not in schemas:
            text = schema_text(name)
            schemas[name] = writer.register_schema(name, "ros2msg", text.encode())
            encoders[name] = serialize_dynamic(name, text)[name]
        channels[topic] = writer.register_channel(topic, "cdr", schemas[name])
    return channels, encoders


class LogWriter:
    """Writes one log: `take` each collected item in order, then `finish`."""

    def __init__(self, plan: dict[str, Any]) -> None:
        from mcap.writer import CompressionType, Writer

        self.plan = plan
        self._epoch = int(plan.get("epoch_ns", 0))  # the log's stamps start here [ns]
        self.grid: dict[str, dict[str, float]] = {}  # the control grid flown, per phase
        self._file = open_for_write(plan["path"])
        self._writer = Writer(self._file, compression=CompressionType.LZ4)
        self._writer.start(profile="ros2", library=f"uuv_casadi {plan['meta']['toolkit']}")
        self._channels, self._encoders = declare(self._writer, tp.TYPES)
        self.counts: dict[str, int] = {}
        self._phase = ""
        self._templates: dict[tuple, Template] = {}
        self._scene: list[dict] | None = plan["scene"]
        statics = []
        for parent, child, rotation in (
            ("map", "earth", _MAP_TO_EARTH),  # ENU to NED
            ("map", "odom", _IDENTITY),  # REP-105: no drift simulated, odom is map
            ("odom", "odom_ned", _MAP_TO_EARTH),  # the NED twin marine stacks use
            ("base_link", "base_link_frd", _FLU_TO_FRD),  # the body's FRD twin
        ):
            static = m.transform(self._epoch, parent, child, (0.0, 0.0, 0.0))
            static["transform"]["rotation"] = rotation
            statics.append(static)
        self._library("/tf_static", 0, {"transforms": statics})
        self._begin()

    def _begin(self) -> None:
        """Put the file's start on disk: the chunk holding the schemas, the channels and
        `/tf_static`, then the metadata (its grid still empty), so a linear reader of a
        file cut later finds what its messages need."""
        flush = getattr(self._writer, "flush", None)  # mcap >= 1.6: finish the open chunk
        if flush is not None:
            flush()
        self._writer.add_metadata(METADATA, self._metadata())
        self._file.flush()

    def _metadata(self) -> dict[str, str]:
        return {**self.plan["meta"], "grid": json.dumps(self.grid)}

    def _add(self, topic: str, ns: int, data: bytes) -> None:
        """`data` logged at the run's time ns [ns] after the epoch."""
        ns += self._epoch
        self._writer.add_message(self._channels[topic], ns, data, ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _library(self, topic: str, ns: int, message: dict) -> None:
        self._add(topic, ns, self._encoders[tp.TYPES[topic]](message))

    def _template(
        self, key: tuple, topic: str, build, n_floats: int, n_stamps: int, widths=()
    ) -> Template:
        template = self._templates.get(key)
        if template is None:
            encode = self._encoders[tp.TYPES[topic]]
            template = Template(encode, build, n_floats, n_stamps, widths)
            self._templates[key] = template
        return template

    def _odometry(
        self, topic: str, ns: int, frame: str, child: str, floats: list, cov: bool, stamp=None
    ):
        """Odometry logged at ns: pose (7), twist (6) and, with `cov`, the position variance
        (3); its header stamped `stamp` [ns] (default: ns)."""

        def build(f, s):
            return {
                "header": _head(s, 0, frame), "child_frame_id": child,
                "pose": {"pose": _pose(f, 0), "covariance": _cov(f, 13) if cov else _cov()},
                "twist": {"twist": {"linear": _xyz(f, 7), "angular": _xyz(f, 10)},
                          "covariance": _cov()},
            }  # fmt: skip

        template = self._template(("odometry", topic), topic, build, 16 if cov else 13, 1)
        self._add(topic, ns, template(floats, ((ns if stamp is None else stamp) + self._epoch,)))

    def take(self, item: tuple) -> None:
        getattr(self, "_" + item[0])(*item[1:])

    def _grid(self, grid: dict[str, dict[str, float]]) -> None:
        """The control grid flown so far (dt [s], horizon, per phase): the metadata's."""
        self.grid = dict(grid)

    def _navs(self, ns, navs) -> None:
        poses = _poses7(navs[:, :6]).tolist()
        for t, pose, nav in zip(ns.tolist(), poses, navs[:, 6:12].tolist(), strict=True):
            self._navigation(t, pose + nav)

    def _navigation(self, ns: int, floats: list) -> None:
        """Own navigation (pose 7, twist 6) with the sensor's stated variances (the plan's
        ``navigation_variance``: [x, y, z, phi, theta, psi, u, v, w, p, q, r], squared
        1-sigma) on the covariances' diagonals; zeros for a plan without them."""
        variance = self.plan.get("navigation_variance") or [0.0] * 12

        def build(f, s):
            return {
                "header": _head(s, 0, "earth"), "child_frame_id": "uuv_nav",
                "pose": {"pose": _pose(f, 0), "covariance": m.covariance(variance[:6])},
                "twist": {"twist": {"linear": _xyz(f, 7), "angular": _xyz(f, 10)},
                          "covariance": m.covariance(variance[6:])},
            }  # fmt: skip

        template = self._template(("navigation",), tp.NAVIGATION, build, 13, 1)
        self._add(tp.NAVIGATION, ns, template(floats, (ns + self._epoch,)))

    def _currents(self, ns, values) -> None:
        for t, value in zip(ns.tolist(), values.tolist(), strict=True):
            self._current(t, value)

    def _decisions(self, ns, rods, changes) -> None:
        for t, rod, change in zip(ns.tolist(), rods.tolist(), changes, strict=True):
            self._decided(t, rod, change)

    def _estimate(self, ns: int, state) -> None:
        """The tracker's estimate after a used fix at ns: state [position, velocity, heading
        (NaN: none yet), the filter's time [s], position variance]."""
        p, v, heading, time_s, variance = state[:3], state[3:6], state[6], state[7], state[8:]
        eta = [*p.tolist(), 0.0, 0.0, 0.0 if math.isnan(heading) else float(heading)]
        pose7 = _eta7(eta)
        floats = pose7 + v.tolist() + [0.0, 0.0, 0.0] + variance.tolist()
        stamp = m.nanoseconds(time_s)
        self._odometry(
            "/mothership/estimate", ns, "earth", "mothership_estimate", floats, True, stamp
        )
        self._transforms(ns, [("earth", "mothership_estimate", pose7)])

    def _steps(self, numbers, changes, stages, tau, pose, y_pred, lag) -> None:
        """A block of K control steps of one horizon length Np, each array per step:
        numbers [ns, dt, ok, solve_ms, QP iterations, slack, residual]; tau (K x inputs),
        pose and y_pred (K x outputs x Np: the reference and the prediction as the
        controller has them); lag: the rpm feedback [tau; its rate] (NaN: none).
        Vectorised over the block; per step only the templates' fill."""
        plan = self.plan
        k_steps, _, n = pose.shape
        etas = np.zeros((k_steps, n, 6))
        etas[:, :, plan["outputs_in_eta"]] = pose.transpose(0, 2, 1)
        paths = _poses7(etas.reshape(-1, 6)).reshape(k_steps, 7 * n).tolist()
        ns_all = numbers[:, 0].astype(np.int64)
        offsets = numbers[:, 1:2] * np.arange(1, n + 1)[None, :]
        stamps = np.empty((k_steps, n + 1), dtype=np.int64)
        stamps[:, 0] = ns_all
        stamps[:, 1:] = m.nanoseconds_of(ns_all[:, None] / 1e9 + offsets)
        stamps = (stamps + self._epoch).tolist()
        predicted = y_pred[:, plan["xyz_in_outputs"], :].transpose(0, 2, 1)  # K x Np x 3
        finite = np.isfinite(predicted).all(axis=(1, 2)).tolist()
        points = predicted.reshape(k_steps, 3 * n).tolist()
        wrench = np.zeros((k_steps, 6))
        wrench[:, plan["dofs"]] = tau
        wrench = wrench.tolist()
        texts = [[f"{v:.6g}" for v in row] for row in numbers[:, 3:7].tolist()]  # unpadded
        feedback = lag.tolist()
        has_feedback = np.isfinite(lag[:, 0]).tolist()
        labels = self.plan["feedback"]
        feedback_of = self._template(
            ("feedback",), tp.FEEDBACK, lambda f, s: m.floats(f, labels), len(labels), 0
        )
        changed = dict(changes)
        path = self._path_template(n)
        line = self._line_template(n)
        for k, ns in enumerate(ns_all.tolist()):
            at = ns + self._epoch  # its stamp
            if ns in changed:
                self._phase = changed[ns]
                self._library("/mission/phase", ns, {"data": self._phase})
            self._add("/controller/wrench", ns, self._wrench(wrench[k], (at,)))
            if has_feedback[k]:
                self._add(tp.FEEDBACK, ns, feedback_of(feedback[k]))
            status = self._status(at, bool(numbers[k, 2]), stages[k], texts[k])
            self._library(tp.DIAGNOSTICS, ns, status)
            self._add("/controller/reference", ns, path(paths[k], stamps[k]))
            if self._scene is not None or not finite[k]:  # the bodies once, frame-locked
                shown = predicted[k].tolist() if finite[k] else []
                one = m.marker(at, "earth", "predicted", 4, (0.0,) * 6, (0.05, 0, 0),
                               (0.2, 0.6, 1, 1), shown)  # fmt: skip
                scene, self._scene = [*(self._scene or []), one], None
                self._library("/scene/markers", ns, {"markers": scene})
            else:
                self._add("/scene/markers", ns, line(points[k], (at,)))

    def _fix(self, ns, usbl, used, measured_ns, rel, heading, sigma, detail) -> None:
        if usbl:
            topic, detail_topic = (tp.USBL_FIX if used else tp.USBL_REJECTED), tp.USBL_DETAIL
        else:
            topic, detail_topic = (tp.CAMERA_FIX if used else tp.CAMERA_REJECTED), tp.CAMERA_DETAIL

        def build(f, s):
            return {"header": _head(s, 0, "uuv_ned"),
                    "pose": {"pose": _pose(f, 0), "covariance": _cov(f, 7)}}  # fmt: skip

        floats = [*rel, *_eta7([0, 0, 0, 0.0, 0.0, heading])[3:], *(v * v for v in sigma)]
        fix = self._template(("fix",), topic, build, 10, 1)
        self._add(topic, ns, fix(floats, (measured_ns + self._epoch,)))
        labels = ("delivered_s", "measured_s", "confidence")
        floats_of = self._template(
            ("detail",), detail_topic, lambda f, s: m.floats(f, labels), 3, 0
        )
        self._add(detail_topic, ns, floats_of(detail))

    def _stamped_vector(self, topic: str, ns: int, frame: str, field: str, v) -> None:
        def build(f, s):
            return {"header": _head(s, 0, frame), field: _xyz(f, 0)}

        template = self._template(("v3", topic), topic, build, 3, 1)
        self._add(topic, ns, template(v, (ns + self._epoch,)))

    def _current(self, ns: int, measured: list[float]) -> None:
        self._stamped_vector(tp.CURRENT, ns, "earth", "vector", measured)

    def _decided(self, ns: int, rod_tip: list[float], stage: str | None) -> None:
        self._stamped_vector(tp.ROD_TIP, ns, "fork", "point", rod_tip)
        if stage is not None:
            self._library("/mission/stage", ns, {"data": stage})

    def _wrench(self, floats, stamps) -> bytes:
        def build(f, s):
            return {"header": _head(s, 0, "uuv"),
                    "wrench": {"force": _xyz(f, 0), "torque": _xyz(f, 3)}}  # fmt: skip

        return self._template(("wrench",), "/controller/wrench", build, 6, 1)(floats, stamps)

    def _status(self, stamp: int, ok: bool, stage: str, texts: list[str]) -> dict:
        """The step's DiagnosticArray at `stamp` [ns]: the numbers as `%.6g` texts, no
        padding (their lengths vary, so the library encodes it, not a `Template`)."""
        keys = ("solve_ms", "qp_iterations", "slack", "residual")
        values = {"ok": str(ok).lower(), **dict(zip(keys, texts, strict=True)),
                  "phase": self._phase, "stage": stage}  # fmt: skip
        status = {
            "level": 0 if ok else 2, "name": "uuv_casadi/controller",
            "message": "ok" if ok else "failed", "hardware_id": "",
            "values": [{"key": k, "value": v} for k, v in values.items()],
        }  # fmt: skip
        return {"header": m.header(stamp, ""), "status": [status]}

    def _path_template(self, n: int) -> Template:
        def build(f, s):
            poses = [{"header": _head(s, k + 1, "earth"), "pose": _pose(f, 7 * k)}
                     for k in range(n)]  # fmt: skip
            return {"header": _head(s, 0, "earth"), "poses": poses}

        return self._template(("path", n), "/controller/reference", build, 7 * n, n + 1)

    def _line_template(self, n: int) -> Template:
        def build(f, s):
            one = m.marker(0, "earth", "predicted", 4, (0.0,) * 6, (0.05, 0, 0),
                           (0.2, 0.6, 1, 1), ())  # fmt: skip
            one["header"]["stamp"] = _stamp(s, 0)
            one["points"] = [_xyz(f, 3 * k) for k in range(n)]
            return {"markers": [one]}

        return self._template(("predicted", n), "/scene/markers", build, 3 * n, 1)

    def _transforms(self, ns: int, frames: list[tuple[str, str, list[float]]]) -> None:
        """One /tf message of (parent, child, [translation, quaternion]) transforms."""
        pairs = tuple((parent, child) for parent, child, _ in frames)

        def build(f, s):
            return {"transforms": [
                {"header": _head(s, k, parent), "child_frame_id": child,
                 "transform": {"translation": _xyz(f, 7 * k),
                               "rotation": {**_xyz(f, 7 * k + 3), "w": f[7 * k + 6]}}}
                for k, (parent, child) in enumerate(pairs)
            ]}  # fmt: skip

        template = self._template(("tf", pairs), "/tf", build, 7 * len(frames), len(frames))
        stamps = (ns + self._epoch,) * len(frames)
        self._add("/tf", ns, template([v for *_, x in frames for v in x], stamps))

    def _rows(self, table) -> None:
        """Timeseries rows [t, eta, nu, ship x y z psi, thrust, navigation eta] (n x cols)."""
        n = len(self.plan["thrusters"])
        ships = np.zeros((len(table), 6))
        ships[:, [0, 1, 2, 5]] = table[:, 13:17]
        truth, ship7, nav7 = (
            _poses7(etas) for etas in (table[:, 1:7], ships, table[:, 17 + n : 23 + n])
        )
        base = rep105_poses(nav7).tolist()
        truth, ship7, nav7 = truth.tolist(), ship7.tolist(), nav7.tolist()
        for k, row in enumerate(table.tolist()):
            self._row(
                m.nanoseconds(row[0]), truth[k], row[7:13], ship7[k], row[17 : 17 + n], nav7[k],
                base[k],
            )  # fmt: skip

    def _row(self, ns: int, truth7, nu, ship7, thrust, nav7, base7) -> None:
        """One row: the true UUV, mother ship and navigation as [position, quaternion], and
        the navigation as REP-105's odom -> base_link (`rep105_poses`)."""
        self._odometry("/uuv/odometry/truth", ns, "earth", "uuv", truth7 + nu, False)

        def build_pose(f, s):
            return {"header": _head(s, 0, "earth"), "pose": _pose(f, 0)}

        topic, at = "/mothership/pose/truth", ns + self._epoch
        self._add(topic, ns, self._template(("pose", topic), topic, build_pose, 7, 1)(ship7, (at,)))
        labels = self.plan["thrusters"]
        topic = "/uuv/thrusters"
        floats_of = self._template(
            ("thrust",), topic, lambda f, s: m.floats(f, labels), len(labels), 0
        )
        self._add(topic, ns, floats_of(thrust))
        level = [*nav7[:3], 0.0, 0.0, 0.0, 1.0]
        frames = [("earth", "uuv", truth7), ("earth", "mothership", ship7),
                  ("earth", "uuv_nav", nav7), ("earth", "uuv_ned", level),
                  ("odom", "base_link", base7)]  # fmt: skip
        self._transforms(ns, frames)
        clock = self._template(("clock",), "/clock", lambda f, s: {"clock": _stamp(s, 0)}, 0, 1)
        self._add("/clock", ns, clock((), (at,)))

    def finish(self, grid: dict | None = None) -> dict[str, int]:
        """Close the file (the metadata the replay reads, with `grid` if given, else the
        last one taken; summary, index); the counts."""
        if grid is not None:
            self.grid = dict(grid)
        self._writer.add_metadata(METADATA, self._metadata())
        self._writer.finish()
        self._file.close()
        return self.counts


def serve(stream, out) -> None:
    """A writer process: pickled frames from the binary `stream` (the plan, then batches of
    items, then {"grid": ...}); prints one JSON line to `out` once the file is begun,
    {"begun": path}, and one when it is finished, {"counts": ...}, or {"error": one line}.
    An input that ends early (the run killed, or cut mid-frame) finishes the file with
    what came."""
    import os
    import pickle
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the run; its log is finished
    writer = None
    try:
        writer = LogWriter(pickle.load(stream))
        _say(out, {"begun": writer.plan["path"]})
        os.nice(10)  # begun: from now on the run first, the writer only has to keep up
        while True:
            try:
                batch = pickle.load(stream)
            except (EOFError, pickle.UnpicklingError):  # the run is gone: keep what came
                batch = {"grid": None}
            if isinstance(batch, dict):  # the end: the grid the run was flown on
                break
            for item in batch:
                writer.take(item)
        _say(out, {"counts": writer.finish(batch["grid"])})
    except Exception as exc:
        if writer is not None:  # what was written stays readable
            try:
                writer.finish()
            except Exception:
                pass
        _say(out, {"error": f"{type(exc).__name__}: {exc}"})


def _say(out, answer: dict) -> None:
    """One JSON line to the run (gone already, if killed: then nobody listens)."""
    try:
        print(json.dumps(answer), file=out, flush=True)
    except OSError:
        pass


if __name__ == "__main__":
    import sys

    serve(sys.stdin.buffer, sys.stdout)
