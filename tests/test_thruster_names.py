"""Thrusters keep the vehicle file's names in every output: timeseries.csv's thrust columns,
metrics.json's saturation, the thrust figure's panels and their limits, and run.mcap's
thrust labels (issue 32: a file's T0 was the CSV's T1). A name that would take another
column's place, or break the log's comma-separated labels, is one line at check and run."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from uuv_casadi.cli import main
from uuv_casadi.errors import ConfigError
from uuv_casadi.fieldlog.recorder import mcap_available
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.plots.run import thrust_figure, thrust_limits_of
from uuv_casadi.reporting import run_to_dir
from uuv_casadi.simulation.log import thruster_columns

from .conftest import PAPER, VEHICLE_FILE

#: The paper vehicle's six units renamed as a user might: counted from 0, the first one
#: with its own limits (so a panel drawn with another unit's limits shows).
NAMES = ["T0", "T1", "T2", "T3", "T4", "T5"]
OWN_LIMITS = {"forward_max_N": 500.0, "reverse_max_N": 300.0}


def _vehicle_file(folder: Path, names: list[str]) -> Path:
    data = yaml.safe_load(VEHICLE_FILE.read_text())
    for unit, name in zip(data["thrusters"]["units"], names, strict=True):
        unit["name"] = name
    data["thrusters"]["units"][0].update(OWN_LIMITS)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "vehicle.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _with_vehicle(scenario, path: Path, duration_s: float = 10.0):
    sim = dataclasses.replace(scenario.settings.simulation, duration_s=duration_s)
    controllers = dataclasses.replace(scenario.settings.controllers, qlpv_backend=Execution.CASADI)
    settings = dataclasses.replace(scenario.settings, simulation=sim, controllers=controllers)
    return dataclasses.replace(
        scenario, settings=settings, vehicle=load_vehicle(path), vehicle_path=path
    )


def _header(folder: Path) -> list[str]:
    with (folder / "timeseries.csv").open() as file:
        return next(csv.reader(file))


@pytest.fixture(scope="module")
def flown(scenario, tmp_path_factory):
    """The PID's first 10 s with the renamed units and with the paper's names (T1..T6),
    the vehicles otherwise the same: (renamed folder, result; paper-named folder, result)."""
    root = tmp_path_factory.mktemp("names")
    out = []
    for label, names in (("renamed", NAMES), ("paper", [f"T{i + 1}" for i in range(6)])):
        flown = _with_vehicle(scenario, _vehicle_file(root / label, names))
        result, _ = run_to_dir(
            flown, "pid", root / label / "out", progress=False, plots=False,
            record=mcap_available(),
        )  # fmt: skip
        out.append((root / label / "out", result))
    return out


def test_the_csv_names_each_thrust_column_after_its_unit(flown):
    (renamed, result), (paper, reference) = flown
    header, paper_header = _header(renamed), _header(paper)
    start = header.index("T0")
    assert header[start : start + 6] == NAMES and "T6" not in header
    assert header[:start] == paper_header[:start] and len(header) == len(paper_header)
    ts, ref = result.timeseries(), reference.timeseries()
    for i, name in enumerate(NAMES):  # the unit, not the position in a count, decides
        np.testing.assert_array_equal(ts[name], ref[f"T{i + 1}"], err_msg=name)
    assert np.abs(ts["T0"]).max() > 1.0  # the first unit works in this case


def test_metrics_name_the_units(flown):
    (renamed, _), _ = flown
    saturation = json.loads((renamed / "metrics.json").read_text())["saturation"]
    assert list(saturation["thrusters"]) == NAMES


def test_the_thrust_figure_draws_each_unit_with_its_own_limits(flown, tmp_path):
    (_, result), _ = flown
    vehicle = load_vehicle(_vehicle_file(tmp_path, NAMES))
    fig = thrust_figure(result.timeseries(), thrust_limits_of(vehicle.thrusters))
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_ylabel() for ax in axes] == [f"{n} thrust [N]" for n in NAMES]
    lines = sorted(line.get_ydata()[0] for line in axes[0].get_lines()[1:3])
    assert lines == [-OWN_LIMITS["reverse_max_N"], OWN_LIMITS["forward_max_N"]]
    assert sorted(line.get_ydata()[0] for line in axes[1].get_lines()[1:3]) == [-600.0, 600.0]


def test_the_logs_thrust_labels_are_the_units_names(flown):
    pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (renamed, result), _ = flown
    with (renamed / "run.mcap").open("rb") as file:
        reader = make_reader(file, decoder_factories=[DecoderFactory()])
        thrusts = [ros for _, _, _, ros in reader.iter_decoded_messages(topics=["/uuv/thrusters"])]
    assert {m.layout.dim[0].label for m in thrusts} == {",".join(NAMES)}
    assert [m.data[0] for m in thrusts] == result.timeseries()["T0"].tolist()


@pytest.mark.parametrize(
    ("name", "expected"),
    [("x", "no other timeseries column"), ("tau_u", "no other timeseries column"),
     ("port,aft", "without a comma"), (" ", "printable name")],
)  # fmt: skip
def test_a_name_that_takes_another_columns_place_is_one_line(tmp_path, capsys, name, expected):
    """check and run refuse it alike, naming the vehicle file and the unit's key."""
    vehicle = _vehicle_file(tmp_path, [name, *NAMES[1:]])
    with pytest.raises(ConfigError, match=expected) as raised:
        thruster_columns(load_vehicle(vehicle), str(vehicle))
    assert str(raised.value).startswith(f"{vehicle}: thrusters.units[0].name: ")
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"], data["mothership"] = str(vehicle), str(PAPER.parent / data["mothership"])
    config = tmp_path / "scenario.yaml"
    config.write_text(yaml.safe_dump(data))
    for command in (["check", str(config)], ["run", str(config), "--out", str(tmp_path / "o")]):
        assert main(command) == 2, command
        said = capsys.readouterr().err.strip().splitlines()
        assert len(said) == 1 and "thrusters.units[0].name" in said[0], (command, said)
    assert not (tmp_path / "o" / "timeseries.csv").exists()  # refused before it flies


def test_the_shipped_vehicles_keep_their_columns():
    """The shipped files name their units T1..Tn: their columns are what they were."""
    for stem, n in (("han2025_uuv", 6), ("bluerov2", 6), ("bluerov2_heavy", 8)):
        vehicle = load_vehicle(VEHICLE_FILE.parent / f"{stem}.yaml")
        assert thruster_columns(vehicle) == tuple(f"T{i + 1}" for i in range(n)), stem
