"""The log's topics and frames, and the map that tells `uuv-casadi replay` where a log
written by someone else keeps its inputs.

Frames (docs/fieldlog.md): ``map`` (ENU, z up, for viewers) is the root, ``earth`` the NED
frame every pose is in (a static transform from ``map``), ``uuv`` and ``mothership`` their
true bodies (x forward, y starboard, z down), ``uuv_nav`` the UUV as it navigates,
``uuv_ned`` a frame at ``uuv_nav``'s origin with earth axes (where relative fixes live),
``mothership_estimate`` the tracked mother ship, ``fork`` the fork mouth in the mother
ship's level frame (the rod tip's frame); and REP-105's ``map > odom > base_link`` (``odom``
static at ``map``, ``base_link`` the navigated pose, ENU / FLU) with ``odom_ned`` and
``base_link_frd`` twins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from uuv_casadi.config import load_yaml
from uuv_casadi.errors import ConfigError


@dataclass(frozen=True)
class Topic:
    """One topic of a run's log: name, ROS 2 type, when it is written, frame, meaning."""

    name: str
    type: str
    rate: str
    frame: str
    meaning: str


NAVIGATION = "/uuv/navigation"
USBL_FIX, USBL_REJECTED, USBL_DETAIL = (
    "/uuv/usbl/fix",
    "/uuv/usbl/fix_rejected",
    "/uuv/usbl/fix_detail",
)
CAMERA_FIX, CAMERA_REJECTED, CAMERA_DETAIL = (
    "/uuv/camera/fix", "/uuv/camera/fix_rejected", "/uuv/camera/fix_detail",
)  # fmt: skip
CURRENT = "/uuv/dvl/current"
ROD_TIP = "/dock/rod_tip"
DIAGNOSTICS = "/controller/diagnostics"
FEEDBACK = "/uuv/thrusters/feedback"

ODOMETRY, POSE, POSE_COV = (
    "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
)  # fmt: skip
FLOATS = "std_msgs/msg/Float64MultiArray"

TOPICS: tuple[Topic, ...] = (
    Topic(NAVIGATION, ODOMETRY, "sensor tick, and t = 0", "earth > uuv_nav",
          "own navigation (INS/DVL), what the vehicle's software sees"),
    Topic(USBL_FIX, POSE_COV, "each USBL fix the estimator used", "uuv_ned",
          "mother ship's point minus the UUV, its reported heading; stamp: measurement time"),
    Topic(USBL_REJECTED, POSE_COV, "each USBL fix it did not use", "uuv_ned", "as above"),
    Topic(USBL_DETAIL, FLOATS, "each USBL fix", "-",
          "[delivered_s, measured_s, confidence]: the fix's times as floats"),
    Topic(CAMERA_FIX, POSE_COV, "each camera fix the estimator used", "uuv_ned",
          "light array's point minus the UUV, the mother ship's heading"),
    Topic(CAMERA_REJECTED, POSE_COV, "each camera fix it did not use", "uuv_ned", "as above"),
    Topic(CAMERA_DETAIL, FLOATS, "each camera fix", "-", "[delivered_s, measured_s, confidence]"),
    Topic(CURRENT, "geometry_msgs/msg/Vector3Stamped", "control step", "earth",
          "the DVL's current measurement [m/s]"),
    Topic(ROD_TIP, "geometry_msgs/msg/PointStamped", "each decision", "fork",
          "the rod tip from the fork mouth (the truth: contact)"),
    Topic(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", "control step", "-",
          "solver ok, solve time, QP iterations, slack, residual; phase and stage"),
    Topic(FEEDBACK, FLOATS, "control step, with rpm feedback", "-",
          "the commanded DOFs' force [N, N m] and its rate, from the thrusters' rpm"),
    Topic("/uuv/odometry/truth", ODOMETRY, "control step", "earth > uuv", "the true UUV"),
    Topic("/mothership/pose/truth", POSE, "control step", "earth", "the true mother ship"),
    Topic("/mothership/estimate", ODOMETRY, "each used fix", "earth > mothership_estimate",
          "the tracker's estimate at its own time (header stamp), velocity, position variance"),
    Topic("/controller/wrench", "geometry_msgs/msg/WrenchStamped", "control step", "uuv",
          "the commanded generalised force [N, N m]"),
    Topic("/uuv/thrusters", FLOATS, "control step", "-", "actual thrust per thruster [N]"),
    Topic("/mission/stage", "std_msgs/msg/String", "when it changes", "-", "the mission stage"),
    Topic("/mission/phase", "std_msgs/msg/String", "when it changes", "-", "the MPC phase"),
    Topic("/controller/reference", "nav_msgs/msg/Path", "control step", "earth",
          "the reference over the horizon"),
    Topic("/scene/markers", "visualization_msgs/msg/MarkerArray", "control step",
          "mothership, uuv, earth",
          "predicted trajectory; the first also the hulls, fork, light array, rod tip"),
    Topic("/tf", "tf2_msgs/msg/TFMessage", "control step; each used fix",
          "earth >, odom >", "uuv, uuv_nav, uuv_ned, mothership, base_link, mothership_estimate"),
    Topic("/clock", "rosgraph_msgs/msg/Clock", "control step", "-",
          "the simulated time, for nodes with use_sim_time"),
    Topic("/tf_static", "tf2_msgs/msg/TFMessage", "t = 0",
          "map > earth, map > odom > odom_ned, base_link > base_link_frd",
          "ENU to NED; REP-105's odom (map's) and the NED / FRD twins"),
)  # fmt: skip
TYPES = {topic.name: topic.type for topic in TOPICS}

#: Message types a replay input may come in.
READABLE = {
    "navigation": (ODOMETRY, POSE_COV, POSE),
    "usbl": (POSE_COV, ODOMETRY, POSE),
    "camera": (POSE_COV, ODOMETRY, POSE),
    "usbl_detail": (FLOATS,),
    "camera_detail": (FLOATS,),
    "current": ("geometry_msgs/msg/Vector3Stamped",),
    "rod_tip": ("geometry_msgs/msg/PointStamped",),
    "diagnostics": ("diagnostic_msgs/msg/DiagnosticArray",),
    "rpm_feedback": (FLOATS,),
    "ship_estimate": (ODOMETRY,),
}
#: Inputs read to be drawn beside the replay, not replayed: not warned about when absent.
OPTIONAL = frozenset({"ship_estimate"})


@dataclass(frozen=True)
class TopicMap:
    """Which topics of a log hold each replay input (`READABLE`'s keys); the toolkit's own
    names by default. `earth_frame`: the frame_id of fixes given as absolute positions in
    the earth (NED) frame (their relative position is taken from own navigation)."""

    navigation: tuple[str, ...] = (NAVIGATION,)
    usbl: tuple[str, ...] = (USBL_FIX, USBL_REJECTED)
    camera: tuple[str, ...] = (CAMERA_FIX, CAMERA_REJECTED)
    usbl_detail: tuple[str, ...] = (USBL_DETAIL,)
    camera_detail: tuple[str, ...] = (CAMERA_DETAIL,)
    current: tuple[str, ...] = (CURRENT,)
    rod_tip: tuple[str, ...] = (ROD_TIP,)
    diagnostics: tuple[str, ...] = (DIAGNOSTICS,)
    rpm_feedback: tuple[str, ...] = (FEEDBACK,)
    ship_estimate: tuple[str, ...] = ("/mothership/estimate",)  # the run's, for replay.png
    earth_frame: str = "earth"
    types: dict[str, str] = field(default_factory=dict)  # topic -> the type the map expects

    def inputs(self) -> dict[str, tuple[str, ...]]:
        return {kind: getattr(self, kind) for kind in READABLE}


#: Most topics a topic map may name, all inputs together.
MAX_MAPPED_TOPICS = 10_000


def load_topic_map(path: Path | str) -> TopicMap:
    """A topic map from YAML: per input a topic, a list of topics, or entries
    ``{topic: NAME, type: pkg/msg/Type}`` (the type, if given, must be the log's).

    Read as every configuration file is (`config.load_yaml`: a regular file of at most
    1 MB, UTF-8, strict YAML); every shape it could take is checked, each failure one
    `UserError` line naming the file, the input and what was expected."""
    source = str(path)
    data = load_yaml(path)
    known = [*READABLE, "earth_frame"]
    for key in data:
        if key not in known:
            raise ConfigError(source, "", f"unknown key {key!r}; expected one of {known}")
    fields: dict = {}
    types: dict[str, str] = {}
    total = 0
    for kind, value in data.items():
        if kind == "earth_frame":
            if not isinstance(value, str) or not value:
                raise ConfigError(source, kind, "expected a frame name")
            fields[kind] = value
            continue
        entries = value if isinstance(value, list) else [] if value is None else [value]
        topics = []
        for i, entry in enumerate(entries):
            where = f"{kind}[{i}]" if isinstance(value, list) else kind
            if isinstance(entry, dict):
                topic, type_name = entry.get("topic"), entry.get("type")
                extra = sorted(str(k) for k in entry if k not in ("topic", "type"))
                if extra or not _is_topic(topic) or (type_name is not None and
                                                     not isinstance(type_name, str)):  # fmt: skip
                    raise ConfigError(source, where, "expected {topic: NAME, type: pkg/msg/Type}")
                if type_name is not None:
                    if type_name not in READABLE[kind]:
                        raise ConfigError(
                            source, where, f"type {type_name!r} cannot be read as {kind}; "
                            f"expected one of {list(READABLE[kind])}",
                        )  # fmt: skip
                    types[topic] = type_name
                topics.append(topic)
            elif _is_topic(entry):
                topics.append(entry)
            else:
                raise ConfigError(source, where, "expected a topic name or {topic, type}")
        total += len(topics)
        if total > MAX_MAPPED_TOPICS:
            raise ConfigError(source, kind, f"expected at most {MAX_MAPPED_TOPICS} topics in all")
        fields[kind] = tuple(topics)
    return TopicMap(**fields, types=types)


def _is_topic(value: object) -> bool:
    return isinstance(value, str) and bool(value)
