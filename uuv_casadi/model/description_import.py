"""A vehicle file from a Gazebo description: ``uuv-casadi model import``.

A URDF, or a xacro expanded with the `xacro` package, with the Gazebo plugins of
uuv_simulator (which DAVE uses too): the underwater-object plugin's hydrodynamic model
(``libuuv_underwater_object_ros_plugin.so``: added mass, linear and quadratic damping,
volume, centre of buoyancy, fluid density) and one thruster plugin per unit
(``libuuv_thruster_ros_plugin.so``: the joint's pose and axis, the thrust conversion
T = k w|w| and the rotor's first-order dynamics). What it cannot convert is one line each
in `Imported.unconverted` (and a comment at the top of the file), never an error.

Frames (docs/vehicles.md "From a Gazebo description"): the URDF's geometry (link and
joint poses, inertials, the centre of buoyancy) is in ROS's body frame, x forward, y left,
z up; the toolkit's body frame is x forward, y starboard, z down, so a vector becomes
(x, -y, -z) and the inertia tensor T3 I T3 with T3 = diag(1, -1, -1). The plugin's 6 x 6
matrices need no turn: uuv_simulator's HMFossen multiplies them by the velocity turned to
(x, -y, -z) (``ToNED``) and turns the force back (``FromNED``), so they already are in the
toolkit's frame, as Fossen's M_A and derivatives.

Every value is written with the element it came from as a YAML comment; `controlled_dofs`
is left out (the derived default). The vehicle file states docking hardware, which no
description has: the rod tip and camera are placed on the hull's underside (the lowest
point of the collision geometry) and marked ``assumed``.
"""

from __future__ import annotations

import math
import textwrap
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uuv_casadi.errors import UserError
from uuv_casadi.model.description_source import expand, parse_robot
from uuv_casadi.model.layout import DOF_NAMES
from uuv_casadi.safe_files import write_bytes

#: ROS body (x forward, y left, z up) to the toolkit's (x forward, y starboard, z down).
T3 = np.diag([1.0, -1.0, -1.0])
#: Plugin file names (without ``lib`` and ``.so``) this importer converts.
UNDERWATER_OBJECT_PLUGINS = ("uuv_underwater_object_ros_plugin", "uuv_underwater_object_plugin")
THRUSTER_PLUGINS = ("uuv_thruster_ros_plugin", "uuv_thruster_plugin")
#: Elements of those plugins that configure topics or logging, not the model: skipped
#: without a line.
NOT_MODEL_ELEMENTS = frozenset(
    {
        "flow_velocity_topic",
        "debug",
        "namespace",
        "linkName",
        "jointName",
        "thrusterID",
        "use_global_current_velocity",
        "robotNamespace",
        "thrust_efficiency_topic",
        "dynamic_state_topic",
    }
)
#: Hydrodynamic-model elements whose default (no effect) is the value given here.
NEUTRAL_HYDRO_ELEMENTS = {
    "scaling_added_mass": 1.0,
    "offset_added_mass": 0.0,
    "scaling_damping": 1.0,
    "offset_linear_damping": 0.0,
    "offset_lin_forward_speed_damping": 0.0,
    "offset_nonlin_damping": 0.0,
    "scaling_volume": 1.0,
    "offset_volume": 0.0,
}
#: Thruster-plugin elements whose default (no effect) is the value given here.
NEUTRAL_THRUSTER_ELEMENTS = {"gain": 1.0, "thrust_efficiency": 1.0, "propeller_efficiency": 1.0}
#: Joint types that do not move (a revolute joint with lower == upper does not either).
FIXED_JOINTS = ("fixed",)
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
#: Relative size below which a computed entry is round-off of a zero (`_vec`).
ROUND_OFF = 1e-12


@dataclass(frozen=True)
class ImportOptions:
    """What the description cannot say: xacro arguments (``name:=value``), where
    ``$(find PKG)`` looks (each folder holds PKG, or PKG below it), the thrust limit when
    no plugin states one [N], gravity [m/s^2] and the vehicle's name (default: the
    robot's)."""

    args: tuple[tuple[str, str], ...] = ()
    package_paths: tuple[Path, ...] = ()
    max_thrust_N: float | None = None
    max_thrust_source: str = "--max-thrust"
    gravity_m_s2: float = 9.81
    name: str | None = None


@dataclass(frozen=True)
class Imported:
    """The vehicle file's text and the lines naming what was not converted."""

    text: str
    unconverted: tuple[str, ...]


@dataclass(frozen=True)
class Pose:
    """A frame in the base link's frame (ROS axes): rotation R and origin p [m]."""

    rotation: np.ndarray
    origin: np.ndarray

    def compose(self, child: Pose) -> Pose:
        return Pose(self.rotation @ child.rotation, self.origin + self.rotation @ child.origin)


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF's roll-pitch-yaw (fixed axes x, y, z): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def to_body_vector(v: Sequence[float]) -> tuple[float, float, float]:
    """A ROS-frame vector in the toolkit's frame: (x, -y, -z)."""
    return tuple(float(c) for c in T3 @ np.asarray(v, dtype=float))  # type: ignore[return-value]


def to_body_inertia(inertia: np.ndarray) -> np.ndarray:
    """A ROS-frame inertia tensor in the toolkit's frame: T3 I T3 (products with y or z
    once change sign: I_xy, I_xz; I_yz keeps its)."""
    return T3 @ inertia @ T3


def _floats(text: str | None, source: str, what: str, count: int | None = None) -> list[float]:
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        raise UserError(f"{source}: {what}: expected numbers, got {text!r}") from None
    if count is not None and len(values) != count:
        raise UserError(f"{source}: {what}: expected {count} numbers, got {len(values)}")
    return values


def _origin(element: ET.Element | None, source: str, what: str) -> Pose:
    """An ``<origin xyz rpy>`` (absent: the identity)."""
    origin = None if element is None else element.find("origin")
    if origin is None:
        return Pose(np.eye(3), np.zeros(3))
    xyz = _floats(origin.get("xyz", "0 0 0"), source, f"{what} <origin xyz>", 3)
    rpy = _floats(origin.get("rpy", "0 0 0"), source, f"{what} <origin rpy>", 3)
    return Pose(rpy_matrix(rpy), np.array(xyz))


@dataclass(frozen=True)
class _Tree:
    """The links' poses in the base (root) link's frame and the joints by child link."""

    base: str
    poses: dict[str, Pose]
    joints: dict[str, ET.Element]


def _tree(robot: ET.Element, source: str) -> _Tree:
    links = [link.get("name", "") for link in robot.findall("link")]
    joints = {}
    for joint in robot.findall("joint"):
        child = joint.find("child")
        parent = joint.find("parent")
        if child is None or parent is None:
            raise UserError(f"{source}: joint {joint.get('name')}: expected <parent> and <child>")
        joints[child.get("link", "")] = joint
    roots = [name for name in links if name not in joints]
    if len(roots) != 1:
        raise UserError(f"{source}: expected one root link (the base link), got {roots}")
    poses = {roots[0]: Pose(np.eye(3), np.zeros(3))}

    def pose_of(name: str, depth: int = 0) -> Pose:
        if name in poses:
            return poses[name]
        joint = joints.get(name)
        if joint is None or depth > len(links):
            raise UserError(f"{source}: link {name}: not connected to the base link")
        parent = joint.find("parent").get("link", "")  # type: ignore[union-attr]
        pose = pose_of(parent, depth + 1).compose(
            _origin(joint, source, f"joint {joint.get('name')}")
        )
        poses[name] = pose
        return pose

    for name in links:
        pose_of(name)
    return _Tree(roots[0], poses, joints)


def _short(name: str) -> str:
    """A link's name without its namespace (``rexrov2/base_link`` -> ``base_link``)."""
    return name.rsplit("/", 1)[-1]


def _fmt(value: float) -> str:
    """A float as YAML: its shortest round-trip repr, rounded to 12 significant digits
    (a sum's or a product's last bits are noise: 1863.2329999999995 is 1863.233)."""
    value = float(f"{float(value):.12g}")
    return repr(0.0 if value == 0 else value)


def _vec(values: Sequence[float], scale: float = 0.0) -> str:
    """A flow list; entries below ROUND_OFF x `scale` written as 0 (a rotation by pi leaves
    1.2e-16 where the description means 0)."""
    return "[" + ", ".join(_fmt(0.0 if abs(v) < ROUND_OFF * scale else v) for v in values) + "]"


# ---------------------------------------------------------------- the conversion


@dataclass(frozen=True)
class _Line:
    """One YAML line and where its value came from (the comment)."""

    text: str
    source: str = ""


class _Writer:
    def __init__(self) -> None:
        self.lines: list[_Line] = []
        self.unconverted: list[str] = []

    def add(self, text: str, source: str = "") -> None:
        self.lines.append(_Line(text, source))

    def skip(self, text: str) -> None:
        self.unconverted.append(text)

    def render(self, header: Sequence[str]) -> str:
        """The header as comments, then the lines, each block's (between blank lines)
        comments aligned."""
        wrapped = [w for h in header for w in textwrap.wrap(h, 92, subsequent_indent="  ")]
        out = [f"# {h}" for h in wrapped]
        block: list[_Line] = []
        for line in [*self.lines, _Line("")]:
            if line.text:
                block.append(line)
                continue
            width = max((len(b.text) for b in block if b.source), default=0) + 2
            out += [f"{b.text:<{width}}# {b.source}" if b.source else b.text for b in block]
            out.append("")
            block = []
        return "\n".join(out).rstrip("\n") + "\n"


def _rigid_body(robot: ET.Element, tree: _Tree, source: str, w: _Writer) -> tuple[float, float]:
    """Mass, CG and inertia of every link merged about the CG (parallel-axis theorem),
    turned to the toolkit's frame; returns (all links' mass, the base link's) [kg]."""
    parts = []
    for link in robot.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "")
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        if mass_el is None or inertia_el is None:
            raise UserError(f"{source}: link {name} <inertial>: expected <mass> and <inertia>")
        mass = _floats(mass_el.get("value"), source, f"link {name} <mass value>", 1)[0]
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        ixx, ixy, ixz, iyy, iyz, izz = (
            _floats(inertia_el.get(k, "0"), source, f"link {name} <inertia {k}>", 1)[0]
            for k in keys
        )
        local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        frame = tree.poses[name].compose(_origin(inertial, source, f"link {name} <inertial>"))
        parts.append((name, mass, frame.origin, frame.rotation @ local @ frame.rotation.T))
    if not parts:
        raise UserError(f"{source}: no link has an <inertial>: expected the vehicle's mass")
    total = sum(m for _, m, _, _ in parts)
    cg = sum(m * c for _, m, c, _ in parts) / total
    inertia = sum(
        rot + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
        for _, m, c, rot in parts
        for d in [c - cg]
    )
    body = to_body_inertia(inertia)
    base = next((p for p in parts if p[0] == tree.base), parts[0])
    n = len(parts)
    merged = f"{n} links' <inertial>" if n > 1 else f"link {_short(base[0])} <inertial>"
    w.add("rigid_body:")
    w.add(
        f"  mass_kg: {_fmt(total)}", f"sum of {merged} <mass> ({_short(base[0])}: {_fmt(base[1])})"
    )
    w.add(
        f"  inertia_kg_m2: {_vec(np.diag(body))}",
        f"{merged} <inertia ixx iyy izz>, merged about the CG, T I T",
    )
    w.add(
        f"  inertia_products_kg_m2: "
        f"{_vec([-body[0, 1], -body[0, 2], -body[1, 2]], float(np.abs(body).max()))}",
        "<inertia ixy ixz iyz> merged: I_xy, I_xz, I_yz = -(T I T) off-diagonals",
    )
    w.add(
        f"  cg_m: {_vec(to_body_vector(cg), 1.0)}",
        f"{merged} <origin xyz>, mass-weighted, (x, -y, -z)",
    )
    movable = [
        j.get("name", "")
        for child, j in tree.joints.items()
        if j.get("type") not in FIXED_JOINTS
        and not _is_locked(j)
        and not _short(child).startswith("thruster")
        and any(p[0] == child for p in parts)
    ]
    if movable:
        w.skip(f"movable joints merged at their zero position: {', '.join(movable)}")
    return total, base[1]


def _is_locked(joint: ET.Element) -> bool:
    limit = joint.find("limit")
    return limit is not None and limit.get("lower", "0") == limit.get("upper", "1")


def _plugins(robot: ET.Element) -> list[ET.Element]:
    return [p for g in robot.findall("gazebo") for p in g.findall("plugin")]


def _plugin_kind(plugin: ET.Element) -> str:
    name = Path(plugin.get("filename", "")).name
    return name.removeprefix("lib").removesuffix(".so")


def _text(element: ET.Element, tag: str) -> str | None:
    child = element.find(tag)
    return None if child is None else (child.text or "").strip()


def _dimensions(
    robot: ET.Element, hydro: ET.Element, tree: _Tree, source: str, w: _Writer
) -> tuple[float, float]:
    """length_m and diameter_m (the plugin's <box>, else the collision boxes' extent);
    returns (length [m], the lowest z of the collision geometry in ROS axes [m], the
    hull's underside; without collision boxes, -height / 2)."""
    lows, highs = [], []
    for link in robot.findall("link"):
        pose = tree.poses[link.get("name", "")]
        for collision in link.findall("collision"):
            box = collision.find("geometry/box")
            if box is None:
                continue
            size = np.array(_floats(box.get("size"), source, "collision <box size>", 3))
            frame = pose.compose(_origin(collision, source, "collision"))
            half = np.abs(frame.rotation) @ (size / 2)
            lows.append(frame.origin - half)
            highs.append(frame.origin + half)
    box = hydro.find("box")
    if box is not None:
        length, width, height = (
            _floats(_text(box, tag), source, f"<box><{tag}>", 1)[0]
            for tag in ("length", "width", "height")
        )
        w.add(f"  length_m: {_fmt(length)}", "underwater-object plugin <box><length>")
        w.add(f"  diameter_m: {_fmt(max(width, height))}", "<box> max(<width>, <height>)")
    elif lows:
        extent = np.max(highs, axis=0) - np.min(lows, axis=0)
        length, height = float(extent[0]), float(extent[2])
        w.add(f"  length_m: {_fmt(length)}", "collision <box> extent in x")
        w.add(
            f"  diameter_m: {_fmt(max(extent[1], extent[2]))}", "collision <box> extent, max(y, z)"
        )
    else:
        raise UserError(
            f"{source}: neither the underwater-object plugin's <box> nor a collision <box>: "
            "expected the vehicle's dimensions"
        )
    bottom = float(np.min(lows, axis=0)[2]) if lows else -height / 2
    return length, bottom


def _hydro_block(plugin: ET.Element, base: str, source: str, w: _Writer) -> ET.Element | None:
    """The plugin's <link> entry of the base link; the others are lines."""
    entry = None
    for link in plugin.findall("link"):
        if link.get("name") == base:
            entry = link
        else:
            w.skip(
                f"underwater-object plugin <link name={link.get('name')}>: only the base link's "
                "model is converted"
            )
    for child in plugin:
        if child.tag not in {"link", "fluid_density", *NOT_MODEL_ELEMENTS}:
            w.skip(f"underwater-object plugin <{child.tag}>: not converted")
    return entry


def _hydrostatics(
    plugin: ET.Element,
    entry: ET.Element,
    masses: tuple[float, float],
    source: str,
    options: ImportOptions,
    w: _Writer,
) -> None:
    """B = volume x fluid density x g (the plugin's, fully submerged), net of the weight
    of every link; the CB turned to the toolkit's frame. `masses`: (all links', the base
    link's) [kg]."""
    mass, base_mass = masses
    density_text = _text(plugin, "fluid_density")
    density = (
        1028.0 if density_text is None else _floats(density_text, source, "<fluid_density>", 1)[0]
    )
    density_from = "<fluid_density>" if density_text is not None else "uuv_simulator's default 1028"
    g = options.gravity_m_s2
    weight = mass * g
    neutral = (_text(entry, "neutrally_buoyant") or "0").lower() in ("1", "true")
    w.add("hydrostatics:")
    if neutral:  # the plugin sets the link's volume to the link's mass / density
        net = base_mass * g - weight
        w.add(f"  net_buoyancy_N: {_fmt(net)}", "<neutrally_buoyant> 1: B = the base link's weight")
    else:
        volume = _floats(_text(entry, "volume"), source, "<volume>", 1)[0]
        net = density * g * volume - weight
        w.add(
            f"  net_buoyancy_N: {_fmt(net)}",
            f"<volume> {_fmt(volume)} m^3 x {density_from} {_fmt(density)} x g - W",
        )
    cob = _text(entry, "center_of_buoyancy")
    cb = [0.0, 0.0, 0.0] if cob is None else _floats(cob, source, "<center_of_buoyancy>", 3)
    w.add(
        f"  cb_m: {_vec(to_body_vector(cb))}",
        f"<center_of_buoyancy> {' '.join(_fmt(c) for c in cb)}, (x, -y, -z)"
        if cob is not None
        else "assumed: no <center_of_buoyancy> (the plugin's default: the link's origin)",
    )
    w.add(f"  gravity_m_s2: {_fmt(g)}", "--gravity (the world's, not in the description)")
    w.add(f"  water_density_kg_m3: {_fmt(density)}", density_from)
    for tag in ("metacentric_width", "metacentric_length", "submerged_height"):
        if entry.find(tag) is not None:
            w.skip(f"<{tag}>: a surface vessel's hydrostatics, not converted")


def _hydrodynamics(entry: ET.Element, source: str, w: _Writer) -> None:
    model = entry.find("hydrodynamic_model")
    if model is None:
        raise UserError(f"{source}: underwater-object plugin: expected a <hydrodynamic_model>")
    kind = _text(model, "type")
    if kind != "fossen":
        raise UserError(
            f"{source}: <hydrodynamic_model><type> {kind}: only 'fossen' (6 x 6 matrices) is "
            "converted; a shape's model (sphere, cylinder, spheroid) states no matrices"
        )
    where = "(already x fwd, y stbd, z down: HMFossen applies it to ToNED velocities)"
    added = _floats(_text(model, "added_mass"), source, "<added_mass>")
    if len(added) != 36:
        raise UserError(f"{source}: <added_mass>: expected 36 numbers (6 x 6), got {len(added)}")
    m_a = np.array(added).reshape(6, 6)
    if np.count_nonzero(m_a - np.diag(np.diag(m_a))):
        w.add("added_mass_matrix:", f"<added_mass> {where}")
        for i, row in enumerate(m_a):
            w.add(f"  - {_vec(row)}", f"<added_mass> row {i + 1}")
    else:
        w.add("added_mass:", f"-<added_mass> diagonal {where}")
        for name, value in zip(
            ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"), np.diag(m_a), strict=True
        ):
            w.add(f"  {name}: {_fmt(-value)}", "-<added_mass> diagonal")
    _damping(model, "linear_damping", ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r"), source, w, where)
    _damping(
        model,
        "quadratic_damping",
        ("X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr"),
        source,
        w,
        where,
    )
    forward = model.find("linear_damping_forward_speed")
    if forward is not None and any(_floats(forward.text, source, "<linear_damping_forward_speed>")):
        w.skip("<linear_damping_forward_speed>: damping proportional to surge speed, not converted")
    for tag, neutral in NEUTRAL_HYDRO_ELEMENTS.items():
        element = model.find(tag)
        if element is None:
            element = entry.find(tag)
        if element is not None and _floats(element.text, source, f"<{tag}>", 1)[0] != neutral:
            w.skip(
                f"<{tag}> {element.text.strip()}: not converted (the file keeps the unscaled "
                "values)"
            )
    known = {
        "type",
        "added_mass",
        "linear_damping",
        "quadratic_damping",
        "linear_damping_forward_speed",
        *NEUTRAL_HYDRO_ELEMENTS,
    }
    for child in model:
        if child.tag not in known:
            w.skip(f"<hydrodynamic_model><{child.tag}>: not converted")


def _damping(
    model: ET.Element, tag: str, names: Sequence[str], source: str, w: _Writer, where: str
) -> None:
    """A diagonal (6 numbers) or full (36) damping element. The plugin's numbers are
    Fossen's derivatives (D = -element; a full linear one becomes D_L); the toolkit's
    quadratic damping is diagonal, so a full one keeps its diagonal with a line."""
    values = _floats(_text(model, tag), source, f"<{tag}>")
    if not values:
        values = [0.0] * 6
        w.skip(f"<{tag}>: absent (zero), as the plugin takes it")
    if len(values) not in (6, 36):
        raise UserError(f"{source}: <{tag}>: expected 6 or 36 numbers, got {len(values)}")
    full = np.array(values).reshape(6, 6) if len(values) == 36 else np.diag(values)
    offdiag = np.count_nonzero(full - np.diag(np.diag(full)))
    if tag == "linear_damping" and offdiag:
        w.add("linear_damping_matrix:", f"-<{tag}> {where}")
        for i, row in enumerate(-full):
            w.add(f"  - {_vec(row)}", f"-<{tag}> row {i + 1}")
        return
    if offdiag:
        w.skip(f"<{tag}>: off-diagonal entries not converted (the toolkit's is diagonal)")
    w.add(f"{tag}:", f"<{tag}> {where}")
    for i, (name, value) in enumerate(zip(names, np.diag(full), strict=True)):
        w.add(f"  {name}: {_fmt(value)}", f"<{tag}>[{i}] ({DOF_NAMES[i]})")


@dataclass(frozen=True)
class _Unit:
    """One converted thruster plugin."""

    name: str
    plugin: str
    joint: str
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    rotor_constant: float | None
    time_constant: float | None
    forward_N: float | None
    reverse_N: float | None
    limit_from: str


def _unit(plugin: ET.Element, robot: ET.Element, tree: _Tree, source: str, w: _Writer) -> _Unit:
    label = plugin.get("name", "?")
    joint_name = _text(plugin, "jointName")
    link_name = _text(plugin, "linkName")
    joint = next((j for j in robot.findall("joint") if j.get("name") == joint_name), None)
    if joint is None and link_name is not None:
        joint = tree.joints.get(link_name)
    if joint is None:
        raise UserError(
            f"{source}: thruster plugin {label}: no <joint> {joint_name} in the description"
        )
    child = joint.find("child").get("link", "")  # type: ignore[union-attr]
    pose = tree.poses[child]
    axis_el = joint.find("axis")
    axis = np.array(
        _floats(
            axis_el.get("xyz") if axis_el is not None else "1 0 0",
            source,
            f"joint {joint.get('name')} <axis>",
            3,
        )
    )
    direction = pose.rotation @ (axis / np.linalg.norm(axis))
    ident = _text(plugin, "thrusterID")
    name = f"thruster_{ident}" if ident is not None else _short(child)
    conversion = plugin.find("conversion")
    kind = None if conversion is None else _text(conversion, "type")
    rotor = None
    if kind == "Basic":
        rotor = _floats(_text(conversion, "rotorConstant"), source, f"{label} <rotorConstant>", 1)[
            0
        ]
    else:
        w.skip(
            f"thruster plugin {label}: <conversion><type> {kind}: not converted (only Basic, "
            "T = k w|w|)"
        )
    dynamics = plugin.find("dynamics")
    dyn = None if dynamics is None else _text(dynamics, "type")
    tau = None
    if dyn == "FirstOrder":
        tau = _floats(_text(dynamics, "timeConstant"), source, f"{label} <timeConstant>", 1)[0]
    else:
        w.skip(f"thruster plugin {label}: <dynamics><type> {dyn}: not converted (only FirstOrder)")
    forward = reverse = None
    limit_from = ""
    t_max, t_min = _text(plugin, "thrustMax"), _text(plugin, "thrustMin")
    c_max, c_min = _text(plugin, "clampMax"), _text(plugin, "clampMin")
    if t_max is not None and t_min is not None:
        forward = _floats(t_max, source, f"{label} <thrustMax>", 1)[0]
        reverse = -_floats(t_min, source, f"{label} <thrustMin>", 1)[0]
        limit_from = "<thrustMax>, -<thrustMin>"
    elif c_max is not None and c_min is not None and rotor is not None:
        hi = _floats(c_max, source, f"{label} <clampMax>", 1)[0]
        lo = _floats(c_min, source, f"{label} <clampMin>", 1)[0]
        forward, reverse = rotor * hi * abs(hi), -rotor * lo * abs(lo)
        limit_from = "k <clampMax>|<clampMax>|, -k <clampMin>|<clampMin>|"
    for tag, neutral in NEUTRAL_THRUSTER_ELEMENTS.items():
        value = _text(plugin, tag)
        if value is not None and _floats(value, source, f"{label} <{tag}>", 1)[0] != neutral:
            w.skip(f"thruster plugin {label}: <{tag}> {value}: not converted")
    known = {
        "conversion",
        "dynamics",
        "thrustMax",
        "thrustMin",
        "clampMax",
        "clampMin",
        *NEUTRAL_THRUSTER_ELEMENTS,
        *NOT_MODEL_ELEMENTS,
    }
    for element in plugin:
        if element.tag not in known:
            w.skip(f"thruster plugin {label}: <{element.tag}>: not converted")
    return _Unit(
        name=name,
        plugin=label,
        joint=joint.get("name", ""),
        position=to_body_vector(pose.origin),
        direction=to_body_vector(direction),
        rotor_constant=rotor,
        time_constant=tau,
        forward_N=forward,
        reverse_N=reverse,
        limit_from=limit_from,
    )


def _thrusters(units: list[_Unit], source: str, options: ImportOptions, w: _Writer) -> None:
    """The thruster block: the shared limit (--max-thrust when no plugin states one),
    the rated rpm from T = k w|w| (w in rad/s: rated w = sqrt(T_max / k)) and the
    first-order lag; a unit that differs carries its own."""
    if not units:
        raise UserError(
            f"{source}: no thruster plugin ({', '.join(THRUSTER_PLUGINS)}): expected the "
            "vehicle's thrusters"
        )
    shared = options.max_thrust_N
    unlimited = [u.name for u in units if u.forward_N is None]
    if unlimited and shared is None:
        raise UserError(
            f"{source}: thrusters {', '.join(unlimited)}: no thrust limit in the description "
            "(no <thrustMax>/<thrustMin> or <clampMax>/<clampMin>); give --max-thrust N"
        )
    limits = [
        (u.forward_N, u.reverse_N) if u.forward_N is not None else (shared, shared) for u in units
    ]
    constants = [u.rotor_constant for u in units]
    known_k = [k for k in constants if k is not None]
    fallback_k = known_k[0] if known_k else None
    rated = []
    for (forward, _), k in zip(limits, constants, strict=True):
        k = fallback_k if k is None else k
        rated.append(1000.0 if k is None else math.sqrt(forward / k) * RPM_PER_RAD_S)
    if fallback_k is None:
        w.skip(
            "no Basic thrust conversion: rated_rpm assumed 1000 (the thrust map then only "
            "scales rpm)"
        )
    taus = [u.time_constant for u in units]
    tau0 = next((t for t in taus if t is not None), None)
    if tau0 is None:
        tau0 = 0.05
        w.skip("no FirstOrder rotor dynamics: lag time_constant_s assumed 0.05 s")
    rated0 = rated[0]
    w.add("thrusters:")
    if shared is not None:
        w.add(
            f"  max_thrust_N: {_fmt(shared)}",
            f"{options.max_thrust_source} (the description states no limit)",
        )
    k_text = _fmt(fallback_k) if fallback_k is not None else "?"
    w.add(
        f"  rated_rpm: {_fmt(rated0)}",
        f"sqrt(max thrust / <rotorConstant> {k_text}) rad/s x 60/(2 pi): T = k w|w|, w in rad/s",
    )
    w.add(f"  lag: {{time_constant_s: {_fmt(tau0)}}}", "<dynamics><type> FirstOrder <timeConstant>")
    w.add("  units:")
    for unit, (forward, reverse), rpm in zip(units, limits, rated, strict=True):
        w.add(f"    - name: {unit.name}", f"thruster plugin {unit.plugin}, joint {unit.joint}")
        w.add(
            f"      position_m: {_vec(unit.position)}",
            "<joint><origin xyz> from the base link, (x, -y, -z)",
        )
        w.add(
            f"      direction: {_vec(unit.direction, 1.0)}",
            "<joint><axis> turned by <origin rpy>, (x, -y, -z)",
        )
        if unit.forward_N is not None:
            w.add(f"      forward_max_N: {_fmt(forward)}", unit.limit_from)
            w.add(f"      reverse_max_N: {_fmt(reverse)}", unit.limit_from)
        if rpm != rated0:
            w.add(f"      rated_rpm: {_fmt(rpm)}", "its own <rotorConstant> or limit")
        if unit.time_constant is not None and unit.time_constant != tau0:
            w.add(
                f"      lag: {{time_constant_s: {_fmt(unit.time_constant)}}}",
                "its own <timeConstant>",
            )
        if unit.forward_N is not None and forward != reverse:
            w.skip(
                f"{unit.name}: forward and reverse limits differ; the rated rpm gives the "
                "forward one"
            )


def write_vehicle_file(
    description: str | Path, out: str | Path, options: ImportOptions = ImportOptions()
) -> Imported:
    """`import_description` written to `out` (`safe_files.write_bytes`: a link or a
    non-regular file there is refused)."""
    imported = import_description(description, options)
    write_bytes(out, imported.text.encode("utf-8"))
    return imported


def import_description(path: str | Path, options: ImportOptions = ImportOptions()) -> Imported:
    """The vehicle file converted from the description at `path` (module docstring)."""
    source = str(path)
    robot = parse_robot(expand(path, options.args, options.package_paths), source)
    tree = _tree(robot, source)
    w = _Writer()
    name = options.name or robot.get("name") or Path(path).stem
    w.add("schema: 2")
    w.add(
        f"name: {name}", f"<robot name> of {Path(path).name}" if options.name is None else "--name"
    )
    w.add("")
    plugins = _plugins(robot)
    hydro_plugins = [p for p in plugins if _plugin_kind(p) in UNDERWATER_OBJECT_PLUGINS]
    if len(hydro_plugins) != 1:
        raise UserError(
            f"{source}: expected one underwater-object plugin ({UNDERWATER_OBJECT_PLUGINS[0]}), "
            f"found {len(hydro_plugins)}"
        )
    plugin = hydro_plugins[0]
    entry = _hydro_block(plugin, tree.base, source, w)
    if entry is None:
        raise UserError(
            f"{source}: underwater-object plugin: no <link name={tree.base}> (the base link)"
        )
    masses = _rigid_body(robot, tree, source, w)
    length, bottom = _dimensions(robot, entry, tree, source, w)
    w.add("")
    _hydrostatics(plugin, entry, masses, source, options, w)
    w.add("")
    _hydrodynamics(entry, source, w)
    w.add("")
    units = [
        _unit(p, robot, tree, source, w) for p in plugins if _plugin_kind(p) in THRUSTER_PLUGINS
    ]
    _thrusters(units, source, options, w)
    w.add("")
    w.add("docking:")
    w.add(
        f"  rod_tip_m: {_vec(to_body_vector([0.0, 0.0, bottom]))}",
        "assumed: no docking rod in a description; under the origin, on the hull's underside",
    )
    w.add(
        f"  camera_m: {_vec(to_body_vector([length / 10, 0.0, bottom]))}",
        "assumed: a downward camera a tenth of the length ahead of the rod",
    )
    others = sorted(
        {
            _plugin_kind(p)
            for p in plugins
            if _plugin_kind(p) not in (*UNDERWATER_OBJECT_PLUGINS, *THRUSTER_PLUGINS)
        }
    )
    if others:
        w.skip(
            f"plugins not converted (the vehicle file has no place for them): {', '.join(others)}"
        )
    args = " ".join(f"{k}:={v}" for k, v in options.args)
    header = [
        f"Imported by `uuv-casadi model import` from {Path(path).as_posix()}"
        f"{' ' + args if args else ''}.",
        "Frames: the description's x forward, y left, z up -> x forward, y starboard, z down:",
        "vectors (x, -y, -z), inertia T I T with T = diag(1, -1, -1); the underwater-object",
        "plugin's matrices as given (already in that frame). controlled_dofs: the derived default.",
        *(f"Not converted: {line}" for line in w.unconverted),
    ]
    return Imported(w.render(header), tuple(w.unconverted))
