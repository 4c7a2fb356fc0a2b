"""Malformed parameter files give one ConfigError naming file, key and expectation."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from uuv_casadi.errors import ConfigError
from uuv_casadi.model.mothership import load_mothership
from uuv_casadi.model.vehicle import load_vehicle

from .conftest import MOTHERSHIP_FILE, VEHICLE_FILE


def _write_variant(tmp_path, mutate, source=VEHICLE_FILE):
    data = yaml.safe_load(source.read_text())
    mutate(data)
    path = tmp_path / "variant.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _set(path: str, value):
    def mutate(data):
        *parents, leaf = path.split(".")
        node = data
        for key in parents:
            node = node[int(key)] if key.isdigit() else node[key]
        node[int(leaf) if leaf.isdigit() else leaf] = value

    return mutate


def _drop_last_thruster(data):
    data["thrusters"]["units"].pop()


CASES = [
    (_set("rigid_body.colour", "red"), r"rigid_body\.colour: unknown key"),
    (_set("rigid_body.mass_kg", -3.0), r"rigid_body\.mass_kg: expected a positive mass"),
    (_set("rigid_body.mass_kg", "heavy"), r"rigid_body\.mass_kg: expected a number"),
    (_set("rigid_body.inertia_kg_m2", [460, 0, 1800]), r"inertia_kg_m2: expected three positive"),
    (_set("rigid_body.inertia_kg_m2", [460, 1400]), r"inertia_kg_m2: expected a list of 3"),
    (_set("added_mass.X_udot", 5000.0), r"added_mass: the mass matrix .* not positive definite"),
    (_set("thrusters.units.0.direction", [1.0, 1.0, 0.0]), r"units\[0\]\.direction: .*unit"),
    (_set("thrusters.lag.a0", -0.5), r"thrusters\.lag\.a0: expected a0 > 0"),
    (_drop_last_thruster, r"thrusters\.units: the thrusters cannot command yaw independently"),
    (lambda d: d["hydrostatics"].pop("net_buoyancy_N"), r"net_buoyancy_N: missing required key"),
]


@pytest.mark.parametrize(("mutate", "message"), CASES)
def test_bad_vehicle_file_names_file_key_and_expectation(tmp_path, mutate, message):
    path = _write_variant(tmp_path, mutate)
    with pytest.raises(ConfigError, match=message) as info:
        load_vehicle(path)
    assert str(info.value).startswith(str(path))
    assert "\n" not in str(info.value)


def test_bad_mothership_file(tmp_path):
    path = _write_variant(tmp_path, _set("fork.opening_angle_deg", 200), MOTHERSHIP_FILE)
    with pytest.raises(ConfigError, match=r"fork\.opening_angle_deg: expected an angle"):
        load_mothership(path)


def test_malformed_yaml_and_missing_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("rigid_body: [1, 2\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        load_vehicle(path)
    with pytest.raises(ConfigError, match="cannot read file"):
        load_vehicle(tmp_path / "absent.yaml")


def test_cli_prints_one_line_and_exits_2(tmp_path):
    path = _write_variant(tmp_path, _set("rigid_body.mass_kg", -1.0))
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "model", "show", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "rigid_body.mass_kg" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_model_show_json(tmp_path):
    import json

    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "model", "show", str(VEHICLE_FILE), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    info = json.loads(proc.stdout)
    assert {"mass_matrix_diag", "max_speed", "lag"} <= set(info)
    # 1440 kg + 217 kg of surge added mass (paper Table 1).
    assert info["mass_matrix_diag"][0] == pytest.approx(1657.0)
    assert info["lag"]["dc_gain"] == pytest.approx(0.56 / 0.57)


class _Unprintable(Exception):
    def __str__(self) -> str:
        raise RuntimeError("no message")


@pytest.mark.parametrize(
    "exc",
    [MemoryError(), RecursionError("a\nb\nc"), _Unprintable(), ValueError("x" * 5000)],
    ids=["empty", "multi-line", "broken-str", "huge"],
)
def test_internal_error_handler_is_total(monkeypatch, capsys, exc):
    """Any exception from a command, whatever its message: exit 1 and one short line."""
    from uuv_casadi import cli

    def explode(args):
        raise exc

    monkeypatch.setattr(cli, "_cmd_model_show", explode)
    assert cli.main(["model", "show", str(VEHICLE_FILE)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uuv-casadi: internal error: ")
    assert len(err) < 300 and type(exc).__name__ in err


def test_config_error_is_one_printable_line_kept_whole():
    """A long path, key and expectation: one printable line, nothing elided from its
    middle (issue 32: a long message was cut in the middle with '...')."""
    from uuv_casadi.errors import ConfigError

    source, long_key = "/tmp/" + "d/" * 100 + "x.yaml", "k" * 500
    err = ConfigError(source, long_key, "bad\nvalue\x00" + "y" * 500)
    text = str(err)
    assert text.isprintable() and "..." not in text
    assert text == f"{source}: {long_key}: bad\\nvalue\\x00{'y' * 500}"


def test_a_pathological_message_is_cut_only_at_its_end():
    from uuv_casadi.errors import MAX_MESSAGE_CHARS, one_line

    text = "start " + "z" * 5000 + " end"
    cut = one_line(text)
    assert len(cut) <= MAX_MESSAGE_CHARS and cut.startswith("start zzz")
    assert cut.endswith(f"... (+{len(text) - cut.index('...')} characters)")
    assert one_line("a" * MAX_MESSAGE_CHARS) == "a" * MAX_MESSAGE_CHARS


@pytest.mark.parametrize("args", [["run", str(VEHICLE_FILE), "--seed", "-1"], ["run"], ["fly"]])
def test_cli_argument_errors_are_one_line(args, capsys):
    from uuv_casadi import cli

    with pytest.raises(SystemExit) as info:
        cli.main(args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uuv-casadi: error: ")


#: uuv_simulator's RexROV2 added-mass matrix as published (uuvsimulator/rexrov2,
#: rexrov2_control/config/model_params_exact.yaml, `Ma`): rounded entry by entry, so
#: M_A[2][5] = 10.774 against M_A[5][2] = 10.775.
REXROV2_MA = [
    [779.79, -6.8773, -103.32, 8.5426, -165.54, -7.8033],
    [-6.8773, 1222, 51.29, 409.44, -5.8488, 62.726],
    [-103.32, 51.29, 3659.9, 6.1112, -386.42, 10.774],
    [8.5426, 409.44, 6.1112, 534.9, -10.027, 21.019],
    [-165.54, -5.8488, -386.42, -10.027, 842.69, -1.1162],
    [-7.8033, 62.726, 10.775, 21.019, -1.1162, 224.32],
]


def _with_matrix(matrix):
    def mutate(data):
        data.pop("added_mass")
        data["added_mass_matrix"] = matrix

    return mutate


def test_a_published_added_mass_matrix_is_accepted_symmetrised_with_a_note(tmp_path, capsys):
    """Issue 32: RexROV2's matrix failed `expected a symmetric M_A` (1e-9) over rounding."""
    import numpy as np

    from uuv_casadi import cli

    path = _write_variant(tmp_path, _with_matrix(REXROV2_MA))
    vehicle = load_vehicle(path)
    m_a = vehicle.added_mass_matrix_array
    published = np.array(REXROV2_MA, dtype=float)
    assert np.array_equal(m_a, m_a.T)
    assert np.array_equal(m_a, (published + published.T) / 2)
    assert m_a[2, 5] == pytest.approx(10.7745, abs=1e-12)
    (note,) = vehicle.notes
    assert "symmetrised" in note and "M_A[2][5] = 10.774, M_A[5][2] = 10.775" in note
    assert "is 0.001 (2.7e-07 of its largest |entry| 3659.9)" in note
    assert cli.main(["model", "show", str(path)]) == 0
    assert f"note: {note}\n" in capsys.readouterr().err  # model show says so too


def test_an_added_mass_matrix_beyond_the_tolerance_names_the_entry_and_both_values(tmp_path):
    """1e-4 x 3659.9 = 0.366: 10.774 against 11.2 (0.426) is refused, naming (2, 5)."""
    matrix = [row[:] for row in REXROV2_MA]
    matrix[5][2] = 11.2
    with pytest.raises(ConfigError) as info:
        load_vehicle(_write_variant(tmp_path, _with_matrix(matrix)))
    assert "added_mass_matrix[2][5]: expected a symmetric M_A: M_A[2][5] = 10.774, " \
        "M_A[5][2] = 11.2 differ by 0.426, more than 0.0001 x its largest |entry| 3659.9" in (
        str(info.value))  # fmt: skip


def test_shipped_vehicles_have_no_notes():
    for name in ("han2025_uuv.yaml", "bluerov2.yaml", "bluerov2_heavy.yaml"):
        assert load_vehicle(VEHICLE_FILE.parent / name).notes == ()
