"""`uuv-casadi model import`: published descriptions converted value by value (issue 35).

The truth is read here from the description itself, independently of the importer: the
hydrodynamic block and the thruster poses from the xacro sources with ElementTree (their
numbers and ``${a*d2r}`` angles evaluated here), the rigid body from the links of the
expanded URDF merged with scipy's rotations and the parallel-axis theorem written out.
Frames: ROS's x forward, y left, z up to the toolkit's x forward, y starboard, z down, so
a vector is (x, -y, -z) and an inertia tensor T I T; the plugin's matrices are already in
the toolkit's frame (uuv_simulator's HMFossen applies them to velocities turned by
``ToNED``), so they must come out as written.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from uuv_casadi.cli import main
from uuv_casadi.model.description_source import expand
from uuv_casadi.model.vehicle import load_vehicle

from .conftest import ROOT
from .docs_blocks import commands, sh_blocks

DATA = ROOT / "tests" / "data"
UUV = DATA / "uuv_simulator"
T = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Vehicle:
    """One published description: its robot file, the files stating the plugin block, the
    base link and the thrusters, its thruster-manager config, and the `controlled_dofs`
    it needs stated (None: the derived default flies it)."""

    name: str
    robot: Path
    hydro: Path
    base: Path
    actuators: Path
    manager: Path
    controlled: tuple[str, ...] | None = None


def _vehicle(name: str, root: Path, hydro: str, base: str, actuators: str, manager: str, **kw):
    urdf = root / f"{name}_description/urdf" if name != "rexrov" else root / "uuv_descriptions/urdf"
    robots = urdf.parent / "robots"
    return Vehicle(
        name, robots / f"{name}_default.xacro", urdf / hydro, urdf / base, urdf / actuators,
        root / manager, **kw,
    )  # fmt: skip


VEHICLES = {
    v.name: v
    for v in (
        _vehicle(
            "rexrov2", DATA / "rexrov2", "rexrov2.gazebo.xacro", "rexrov2_base.xacro",
            "rexrov2_actuators.xacro", "rexrov2_control/config/thruster_manager.yaml",
        ),
        _vehicle(
            "rexrov", UUV, "rexrov.gazebo.xacro", "rexrov_base.xacro", "rexrov_actuators.xacro",
            "uuv_thruster_manager/config/rexrov/thruster_manager.yaml",
        ),
        # Three thrusters (two aft, one vertical) act on surge, heave, pitch and yaw with
        # rank 3: the file must state what to command (the import says so in one line).
        _vehicle(
            "desistek_saga", DATA / "desistek_saga", "desistek_saga_base.urdf.xacro",
            "desistek_saga_base.urdf.xacro", "desistek_saga_thrusters.xacro",
            "desistek_saga_control/config/thruster_manager.yaml",
            controlled=("surge", "heave", "yaw"),
        ),
    )
}  # fmt: skip


@pytest.fixture(scope="module", params=sorted(VEHICLES))
def imported(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """(vehicle, the written file, its YAML mapping, the loaded vehicle)."""
    vehicle = VEHICLES[request.param]
    out = tmp_path_factory.mktemp(vehicle.name) / f"{vehicle.name}.yaml"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(
            [
                "model", "import", str(vehicle.robot), "--package-path", str(UUV),
                "--thruster-manager", str(vehicle.manager), "--out", str(out),
            ]
        )  # fmt: skip
    data = yaml.safe_load(out.read_text(encoding="utf-8"))
    assert "controlled_dofs" not in data
    if vehicle.controlled is None:
        assert code == 0, err.getvalue()
        return vehicle, out, data, load_vehicle(out)
    refusal = [ln for ln in err.getvalue().splitlines() if not ln.startswith("note:")]
    assert code == 2 and len(refusal) == 1 and "state controlled_dofs" in refusal[0]
    assert str(out) in refusal[0]
    stated = out.with_name(f"{vehicle.name}_stated.yaml")
    dofs = ", ".join(vehicle.controlled)
    line = f"controlled_dofs: [{dofs}]  # stated here: the import leaves it out\n"
    stated.write_text(out.read_text(encoding="utf-8") + line)
    return vehicle, stated, data, load_vehicle(stated)


def _numbers(text: str | None) -> np.ndarray:
    return np.array([float(v) for v in (text or "").split()])


def _properties(*paths: Path) -> dict[str, float | str]:
    """The xacro properties of `paths` (and pi), each evaluated here: a number, a
    ``${expression}`` of earlier ones, or a string of numbers kept as text."""
    ns = "{http://www.ros.org/wiki/xacro}"
    values: dict[str, float | str] = {"pi": math.pi}
    for path in paths:
        for prop in ET.parse(path).getroot().iter(f"{ns}property"):
            value = _evaluate(prop.get("value", ""), values)
            with contextlib.suppress(ValueError):
                value = float(value)
            values[prop.get("name")] = value
    return values


def _evaluate(text: str, values: dict[str, float | str]) -> str:
    """`text` with each ``${...}`` replaced by its value (arithmetic over `values`)."""
    scope = {"__builtins__": {}, **{k: v for k, v in values.items() if isinstance(v, float)}}

    def value(match: re.Match[str]) -> str:
        if isinstance(values.get(match[1].strip()), str):  # a string property (a vector)
            return str(values[match[1].strip()])
        try:
            return repr(float(eval(match[1], scope)))
        except (NameError, SyntaxError, TypeError):  # a string (a namespace): kept
            return match[0]

    return re.sub(r"\$\{([^}]*)\}", value, text)


def _common(vehicle: Vehicle) -> dict[str, float | str]:
    files = [UUV / "uuv_descriptions/urdf/common.urdf.xacro", vehicle.hydro, vehicle.base]
    return _properties(*dict.fromkeys(files))


def _hydro_source(vehicle: Vehicle) -> ET.Element:
    """The plugin's <link> block, its ``${...}`` evaluated."""
    text = _evaluate(vehicle.hydro.read_text(encoding="utf-8"), _common(vehicle))
    return ET.fromstring(text.encode()).find(".//link/hydrodynamic_model/..")


def test_hydrodynamics_as_written(imported) -> None:
    """Added mass (6 x 6), linear and quadratic damping as the description writes them
    (already the toolkit's frame); the loaded M_A is their symmetric part."""
    vehicle, _, data, params = imported
    model = _hydro_source(vehicle).find("hydrodynamic_model")
    m_a = _numbers(model.findtext("added_mass")).reshape(6, 6)
    if "added_mass_matrix" in data:
        assert np.array_equal(np.array(data["added_mass_matrix"]), m_a)
    else:  # a diagonal M_A, as Fossen's derivatives
        assert np.count_nonzero(m_a - np.diag(np.diag(m_a))) == 0
        assert list(data["added_mass"].values()) == list(-np.diag(m_a))
    np.testing.assert_allclose(params.added_mass_matrix_array, (m_a + m_a.T) / 2, rtol=0, atol=0)
    linear = list(data["linear_damping"].values())
    quadratic = list(data["quadratic_damping"].values())
    assert linear == list(_numbers(model.findtext("linear_damping")))
    assert quadratic == list(_numbers(model.findtext("quadratic_damping")))
    assert list(data["linear_damping"]) == ["X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r"]


def test_hydrostatics(imported) -> None:
    """B = volume x fluid density x g (or, neutrally buoyant, the base link's weight); net
    of the weight of every link's mass; the CB at (x, -y, -z) of the description's."""
    vehicle, _, data, params = imported
    link = _hydro_source(vehicle)
    props = _common(vehicle)
    volume = float(link.findtext("volume"))
    cob = _numbers(link.findtext("center_of_buoyancy"))
    robot_text = _evaluate(vehicle.robot.read_text(encoding="utf-8"), props)
    plugin_text = robot_text + _evaluate(vehicle.hydro.read_text(encoding="utf-8"), props)
    density = float(re.search(r"<fluid_density>\s*([\d.]+)", plugin_text)[1])
    g = 9.81
    assert params.hydrostatics.water_density_kg_m3 == density
    if link.findtext("neutrally_buoyant").strip() == "1":
        assert params.buoyancy_N == pytest.approx(float(props["mass"]) * g, rel=1e-12)
    else:
        assert params.buoyancy_N == pytest.approx(volume * density * g, rel=1e-12)
    assert params.weight_N == pytest.approx(params.rigid_body.mass_kg * g, rel=1e-12)
    assert data["hydrostatics"]["cb_m"] == [cob[0], -cob[1], -cob[2]]
    assert data["hydrostatics"]["cb_m"][2] < 0  # above the origin: z down
    assert params.rigid_body.length_m == float(link.find("box").findtext("length"))


def _merged_links(vehicle: Vehicle) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, CG and inertia about the CG (ROS axes) of the expanded URDF's links."""
    robot = ET.fromstring(expand(vehicle.robot, package_paths=(UUV,)))
    joints = {j.find("child").get("link"): j for j in robot.findall("joint")}

    def pose(name: str) -> tuple[Rotation, np.ndarray]:
        if name not in joints:
            return Rotation.identity(), np.zeros(3)
        joint = joints[name]
        rot, pos = pose(joint.find("parent").get("link"))
        origin = joint.find("origin")
        local = Rotation.from_euler("xyz", _numbers(origin.get("rpy")))
        return rot * local, pos + rot.apply(_numbers(origin.get("xyz")))

    masses, centres, tensors = [], [], []
    for link in robot.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        rot, pos = pose(link.get("name"))
        origin = inertial.find("origin")
        local = Rotation.from_euler("xyz", _numbers(origin.get("rpy", "0 0 0")))
        i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
        tensor = np.array(
            [
                [i["ixx"], i["ixy"], i["ixz"]],
                [i["ixy"], i["iyy"], i["iyz"]],
                [i["ixz"], i["iyz"], i["izz"]],
            ]
        )
        r = (rot * local).as_matrix()
        masses.append(float(inertial.find("mass").get("value")))
        centres.append(pos + rot.apply(_numbers(origin.get("xyz"))))
        tensors.append(r @ tensor @ r.T)
    m = np.array(masses)
    cg = (m[:, None] * np.array(centres)).sum(axis=0) / m.sum()
    inertia = np.zeros((3, 3))
    for mass, c, tensor in zip(m, centres, tensors, strict=True):
        d = c - cg
        inertia += tensor + mass * (d @ d * np.eye(3) - np.outer(d, d))
    return float(m.sum()), cg, inertia


def test_rigid_body_merges_every_link(imported) -> None:
    """Mass, CG and inertia of all links (sensors and propellers included) about the CG,
    in the toolkit's frame: products I_xy = -(T I T)[0, 1], ... (Fossen's eq. 3.33)."""
    vehicle, _, _, params = imported
    mass, cg, inertia = _merged_links(vehicle)
    body = T @ inertia @ T
    rb = params.rigid_body
    assert rb.mass_kg == pytest.approx(mass, rel=1e-11)
    np.testing.assert_allclose(rb.cg_m, T @ cg, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rb.inertia_matrix(), body, rtol=1e-11, atol=1e-9)
    # The base link dominates: its stated numbers, the products' signs turned.
    base_text = _evaluate(vehicle.base.read_text(encoding="utf-8"), _common(vehicle))
    base = ET.fromstring(base_text.encode()).find(".//link/inertial")
    stated = {k: float(v) for k, v in base.find("inertia").attrib.items()}
    assert rb.inertia_kg_m2[0] == pytest.approx(stated["ixx"], rel=1e-2)
    ixy, ixz, iyz = rb.inertia_products_kg_m2
    assert ixy == pytest.approx(stated["ixy"], rel=1e-2, abs=1e-4)
    assert ixz == pytest.approx(stated["ixz"], rel=1e-2, abs=1e-4)
    assert iyz == pytest.approx(-stated["iyz"], rel=1e-2, abs=1e-4)


def test_thrusters_pose_axis_map_and_lag(imported) -> None:
    """Each thruster at (x, -y, -z) of its joint's origin, thrusting along T R(rpy) e_x;
    T = k w|w| with w in rad/s: K_f [N/rpm^2] = k (2 pi / 60)^2; the first-order lag's
    time constant; the limit from the thruster manager."""
    vehicle, _, _, params = imported
    props = _common(vehicle)
    text = _evaluate(vehicle.actuators.read_text(encoding="utf-8"), props)
    snippets = "".join(p.read_text(encoding="utf-8") for p in vehicle.base.parent.glob("*.xacro"))
    rotor = float(re.search(r'rotor_constant="([\d.eE+-]+)"', snippets)[1])
    tau = float(re.search(r'dyn_time_constant="([\d.eE+-]+)"', snippets)[1])
    origins = re.findall(r'thruster_id="(\d+)">\s*<origin xyz="([^"]+)" rpy="([^"]+)"', text)
    units = {u.name: u for u in params.thrusters.units}
    count = {"rexrov2": 6, "rexrov": 8, "desistek_saga": 3}[vehicle.name]
    assert len(units) == len(origins) == count
    for ident, xyz, rpy in origins:
        unit = units[f"thruster_{ident}"]
        axis = Rotation.from_euler("xyz", _numbers(rpy)).apply([1.0, 0.0, 0.0])
        np.testing.assert_allclose(unit.position_m, T @ _numbers(xyz), rtol=0, atol=1e-12)
        np.testing.assert_allclose(unit.direction, T @ axis, rtol=0, atol=1e-11)
    limit = yaml.safe_load(vehicle.manager.read_text())["thruster_manager"]["max_thrust"]
    thr = params.thrusters
    assert thr.max_thrust_N == limit
    np.testing.assert_allclose(
        thr.forward_coefficients, rotor * (2 * math.pi / 60) ** 2, rtol=1e-10
    )
    assert [lag.time_constant_s for lag in thr.lags] == [tau] * len(units)
    assert params.controlled_dofs == vehicle.controlled  # the import leaves it out


def test_file_is_commented_and_model_show_loads(imported, capsys) -> None:
    """`schema: 2` first, every value line with its source as a comment, and `model show`
    accepts the file."""
    vehicle, out, _, _ = imported
    lines = [ln for ln in out.read_text(encoding="utf-8").splitlines() if ln.strip()]
    body = [ln for ln in lines if not ln.startswith("#")]
    assert body[0] == "schema: 2"
    valued = [ln for ln in body[1:] if not ln.rstrip().endswith(":") and "# " not in ln]
    assert valued == [], "a value without its source"
    assert main(["model", "show", str(out)]) == 0
    dofs = vehicle.controlled or ("surge", "sway", "heave", "roll", "pitch", "yaw")
    assert f"control: {', '.join(dofs)} controlled" in capsys.readouterr().out


# ------------------------------------------------------------------ small URDFs, bad input

BASE = """<robot name="{name}">
  <link name="base_link">
    <inertial><mass value="10"/><origin xyz="0 0 0"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  {links}
  <gazebo><plugin name="uuv_plugin" filename="libuuv_underwater_object_ros_plugin.so">
    <fluid_density>1000</fluid_density>
    <link name="base_link"><volume>0.0102</volume><center_of_buoyancy>0 0 0.05</center_of_buoyancy>
      <box><width>0.5</width><length>1.0</length><height>0.4</height></box>
      <hydrodynamic_model><type>fossen</type>
        <added_mass>5 0 0 0 0 0  0 6 0 0 0 0  0 0 7 0 0 0
          0 0 0 .1 0 0  0 0 0 0 .1 0  0 0 0 0 0 .1</added_mass>
        <linear_damping>-1 -2 -3 -.1 -.1 -.1</linear_damping>
        <quadratic_damping>-4 -5 -6 -.2 -.2 -.2</quadratic_damping>
      </hydrodynamic_model></link>
  </plugin></gazebo>
  {thrusters}
  {extra}
</robot>
"""
THRUSTER = """<joint name="t{i}_joint" type="continuous"><origin xyz="{xyz}" rpy="{rpy}"/>
  <axis xyz="1 0 0"/><parent link="base_link"/><child link="t{i}"/></joint>
  <link name="t{i}"/>
  <gazebo><plugin name="t{i}_model" filename="libuuv_thruster_ros_plugin.so">
    <linkName>t{i}</linkName><jointName>t{i}_joint</jointName><thrusterID>{i}</thrusterID>
    <dynamics><type>FirstOrder</type><timeConstant>0.1</timeConstant></dynamics>
    <conversion>{conversion}</conversion>
    <thrustMin>-40</thrustMin><thrustMax>50</thrustMax>
  </plugin></gazebo>"""
BASIC = "<type>Basic</type><rotorConstant>0.001</rotorConstant>"
#: Six thrusters that command every DOF (the allocation's rank is 6).
POSES = [
    ("0.4 0.2 0", "0 0 0.785398"), ("0.4 -0.2 0", "0 0 -0.785398"),
    ("-0.4 0.2 0", "0 0 2.356194"), ("-0.4 -0.2 0", "0 0 -2.356194"),
    ("0 0.2 0", "0 -1.570796 0"), ("0 -0.2 0", "0 -1.570796 0"),
]  # fmt: skip


def _urdf(tmp_path: Path, links: str = "", extra: str = "", conversion: str = BASIC) -> Path:
    thrusters = "\n".join(
        THRUSTER.format(i=i, xyz=xyz, rpy=rpy, conversion=conversion)
        for i, (xyz, rpy) in enumerate(POSES)
    )
    path = tmp_path / "small.urdf"
    text = BASE.format(name="small", links=links, thrusters=thrusters, extra=extra)
    path.write_text(text, encoding="utf-8")
    return path


def _run(path: Path, tmp_path: Path, capsys, *extra: str) -> tuple[int, str, Path]:
    out = tmp_path / "out.yaml"
    code = main(["model", "import", str(path), "--out", str(out), *extra])
    return code, capsys.readouterr().err, out


def test_product_of_inertia_sign_from_point_masses(tmp_path: Path, capsys) -> None:
    """Two 1 kg point masses at ROS (1, 1, 0) and (-1, -1, 0): sum(x y m) = 2 in ROS axes,
    -2 with y to starboard, so the toolkit's I_xy (Fossen: the integral of x y dm) is -2,
    and I_zz gains m (x^2 + y^2) = 4; the CG stays at the origin."""
    points = "".join(
        f'<link name="p{k}"><inertial><mass value="1"/><origin xyz="0 0 0"/>'
        f'<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
        f'<joint name="p{k}_j" type="fixed"><origin xyz="{xyz}"/><parent link="base_link"/>'
        f'<child link="p{k}"/></joint>'
        for k, xyz in enumerate(("1 1 0", "-1 -1 0"))
    )
    code, err, out = _run(_urdf(tmp_path, links=points), tmp_path, capsys)
    assert code == 0, err
    rb = load_vehicle(out).rigid_body
    assert rb.mass_kg == 12.0
    assert rb.inertia_products_kg_m2 == pytest.approx((-2.0, 0.0, 0.0), abs=1e-12)
    assert rb.inertia_kg_m2 == pytest.approx((1 + 2, 1 + 2, 1 + 4), abs=1e-12)
    assert rb.cg_m == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    params = load_vehicle(out)
    assert params.thrusters.upper_N.tolist() == [50.0] * 6  # <thrustMax>
    assert params.thrusters.lower_N.tolist() == [-40.0] * 6  # <thrustMin>
    assert params.buoyancy_N == pytest.approx(0.0102 * 1000 * 9.81, rel=1e-12)
    assert params.added_mass.X_udot == -5.0  # a diagonal M_A as derivatives


def test_unknown_plugin_and_other_curve_are_a_line(tmp_path: Path, capsys) -> None:
    """A plugin it does not know and a thrust curve of another kind: one line each, and
    the file is still written and loads."""
    extra = '<gazebo><plugin name="x" filename="libfancy_sonar_plugin.so"/></gazebo>'
    bessa = (
        "<type>Bessa</type><rotorConstantL>0.001</rotorConstantL>"
        "<rotorConstantR>0.001</rotorConstantR><deltaL>-1</deltaL><deltaR>1</deltaR>"
    )
    code, err, out = _run(_urdf(tmp_path, extra=extra, conversion=bessa), tmp_path, capsys)
    assert code == 0, err
    lines = err.splitlines()
    assert any("not converted" in ln and "fancy_sonar_plugin" in ln for ln in lines)
    assert sum("<conversion><type> Bessa" in ln for ln in lines) == 6
    assert "fancy_sonar_plugin" in out.read_text(encoding="utf-8")  # also a comment
    load_vehicle(out)


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("missing", "no such file"),
        ("malformed", "malformed XML"),
        ("malformed_xacro", "xacro could not expand it"),
        ("no_limit", "give --max-thrust N"),
        ("not_robot", "expected a URDF"),
    ],
)
def test_bad_input_is_one_line(tmp_path: Path, capsys, case: str, expected: str) -> None:
    path = tmp_path / "bad.urdf"
    if case == "malformed":
        path.write_text("<robot name='x'><link name='a'></robot>", encoding="utf-8")
    elif case == "malformed_xacro":
        path = tmp_path / "bad.xacro"
        path.write_text("<robot xmlns:xacro='http://www.ros.org/wiki/xacro'><link>", "utf-8")
    elif case == "no_limit":
        path = _urdf(tmp_path)
        path.write_text(re.sub(r"<thrust(Min|Max)>[^<]*</thrust(Min|Max)>", "", path.read_text()))
    elif case == "not_robot":
        path.write_text("<sdf version='1.6'/>", encoding="utf-8")
    code, err, _ = _run(path, tmp_path, capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert expected in err and str(path) in err


def test_xacro_arg_and_missing_package(tmp_path: Path, capsys) -> None:
    """--arg reaches the xacro (here the namespace, so the links' names); a $(find PKG)
    that no folder holds is one line naming the package and --package-path."""
    robot = VEHICLES["rexrov2"].robot
    code, err, out = _run(robot, tmp_path, capsys, "--package-path", str(UUV),
                          "--max-thrust", "1540", "--arg", "namespace:=other")  # fmt: skip
    assert code == 0, err
    assert "joint other/thruster_0_joint" in out.read_text(encoding="utf-8")
    code, err, _ = _run(robot, tmp_path, capsys, "--max-thrust", "1540")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "$(find uuv_descriptions)" in err and "--package-path" in err
    code, err, _ = _run(robot, tmp_path, capsys, "--arg", "novalue")
    assert code == 2 and "expected name:=value" in err


def test_shipped_files_are_the_documented_imports(tmp_path: Path, capsys, monkeypatch) -> None:
    """docs/vehicles.md's `model import` commands (parse-only there: its working copy has
    no tests/data) write exactly the shipped models/rexrov2.yaml and models/rexrov.yaml."""
    page = ROOT / "docs" / "vehicles.md"
    block = next(b for b in sh_blocks(page) if "model import" in b.text)
    imports = [c[1:] for c in commands(block.text) if c[1:3] == ["model", "import"]]
    assert len(imports) == 2
    monkeypatch.chdir(ROOT)
    for argv in imports:
        out = argv.index("--out") + 1
        shipped = ROOT / argv[out]
        argv[out] = str(tmp_path / shipped.name)
        assert main(argv) == 0, capsys.readouterr().err
        written = (tmp_path / shipped.name).read_text(encoding="utf-8")
        assert written == shipped.read_text(encoding="utf-8"), shipped
