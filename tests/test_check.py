"""`uuv-casadi check`: a scenario validated without running it, every setting shown, the
code defaults the paper scenario's except where marked scenario-specific."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import pytest
import yaml

from uuv_casadi.config import from_mapping, load_yaml
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.layers import scenario_mapping
from uuv_casadi.scenario.resolved import (
    PAPER_SCALED,
    SCENARIO_SPECIFIC,
    resolved_lines,
    scale_notes,
    settings_items,
)
from uuv_casadi.scenario.settings import ScenarioFile

from .conftest import PAPER, ROOT, scenario_variant

BLUEROV2 = ROOT / "configs" / "bluerov2_docking.yaml"


def _check(path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "check", str(path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip


def _differing_defaults(settings, given, path="") -> set[str]:
    """Keys the file states whose code default differs from the file's value."""
    found: set[str] = set()
    for f in dataclasses.fields(settings):
        if not f.init or not isinstance(given, dict) or f.name not in given:
            continue
        value, key = getattr(settings, f.name), f"{path}{f.name}"
        if dataclasses.is_dataclass(value):
            found |= _differing_defaults(value, given[f.name], f"{key}.")
        elif isinstance(value, dict):
            for k, item in value.items():
                name = getattr(k, "value", k)
                if dataclasses.is_dataclass(item):
                    found |= _differing_defaults(item, given[f.name].get(name), f"{key}.{name}.")
        else:
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                continue  # required: no default to differ
            if default != value:
                found.add(key)
    return found


def test_code_defaults_are_the_paper_scenarios_but_the_scenario_specific_keys():
    raw = load_yaml(PAPER)
    assert _differing_defaults(from_mapping(ScenarioFile, raw, str(PAPER)), raw) == set(
        SCENARIO_SPECIFIC
    )


def test_left_out_keys_resolve_to_the_paper_scenario(tmp_path):
    def drop(data):
        del data["estimator"]["process_noise_acc"], data["estimator"]["reacquire_after"]
        del data["mission"]["switch_xy_threshold_m"], data["sensors"]["navigation"]

    assert (
        load_scenario(scenario_variant(tmp_path, drop)).settings
        == load_scenario(scenario_variant(tmp_path / "..", lambda d: None)).settings
    )


def test_check_prints_every_setting_and_marks_the_defaults():
    proc = _check(PAPER)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for section in ("mpc:", "simulation:", "sensors:", "estimator:", "mission:", "controllers:"):
        assert f"\n{section}" in out
    assert "      exact_substeps: 8  # default\n" in out  # left out of the paper file
    assert "      horizon: 60\n" in out  # stated
    assert "scenario-specific" not in proc.stderr
    assert "tuned for a vehicle" not in proc.stderr  # the defaults' own vehicle
    assert "  # from the vehicle\n" not in out  # max_force is stated
    assert "  position_m: 0.5\n" in out  # metrics: stated
    assert "duration_s (1200 s) is shorter than mission.t_max_s (1500 s)" in proc.stderr


def test_check_flags_a_left_out_scenario_specific_key(tmp_path):
    path = scenario_variant(tmp_path, lambda d: d["mpc"]["phases"]["long"].pop("horizon"))
    proc = _check(path)
    assert proc.returncode == 0, proc.stderr
    assert "horizon: 30  # default; scenario-specific: state it (mpc.phases.long.horizon)" in (
        proc.stdout
    )
    assert "not the paper scenario's: mpc.phases.long.horizon" in proc.stderr


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["sensors"]["optical"].update(outlier_size_m=-1.0), r"outlier_size_m"),
        (lambda d: d["estimator"].update(colour=1), r"estimator\.colour: unknown key"),
        (lambda d: d["mission"].update(min_confidence=1.5), r"mission\.min_confidence: .*\[0, 1\]"),
        (lambda d: d["mission"].update(switch_xy_threshold_m=0), r"switch_xy_threshold_m: .*> 0"),
        (lambda d: d["mission"].update(long_range_offset_m=-2), r"long_range_offset_m: .*>= 0"),
        (lambda d: d.update(metrics={"colour": 1}), r"scenario\.yaml: metrics\.colour: unknown"),
        (lambda d: d["metrics"].update(position_m=0), r"yaml: metrics\.position_m: .*positive"),
        (lambda d: d["sensors"]["usbl"].update(outages_s=[[50, 40]]), r"usbl\.outages_s"),
        (
            lambda d: d["mpc"]["phases"]["long"]["constraints"].update(depth_margin_m=-0.5),
            r"long\.constraints\.depth_margin_m: expected a margin >= 0",
        ),
    ],
)
def test_check_rejects_a_bad_file_in_one_line(tmp_path, edit, message):
    import re

    proc = _check(scenario_variant(tmp_path, edit))
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), proc.stderr


def _stated(mapping, key: str) -> bool:
    for part in key.split("."):
        if not isinstance(mapping, dict) or part not in mapping:
            return False
        mapping = mapping[part]
    return True


def _resolved(settings, key: str):
    """The value at a dotted key of loaded settings (dict keys by their enum's value)."""
    value = settings
    for part in key.split("."):
        if value is None:
            return None
        if isinstance(value, dict):
            value = {getattr(k, "value", k): v for k, v in value.items()}[part]
        else:
            value = getattr(value, part)
    return value


def test_bluerov2_check_notes_the_left_out_defaults_tuned_for_the_paper_vehicle():
    """13.5 kg against 1440 kg (the two vehicle files): 1440 / 13.5 = 106.7, '107x lighter';
    one note per left-out paper-scaled setting with a value, none for a stated one."""
    masses = [load_yaml(ROOT / "models" / f)["rigid_body"]["mass_kg"]
              for f in ("han2025_uuv.yaml", "bluerov2_heavy.yaml")]  # fmt: skip
    assert masses == [1440, 13.5]
    proc = _check(BLUEROV2)
    assert proc.returncode == 0, proc.stderr
    import re

    pattern = re.compile(
        r"note: (\S+) left to its default (\S+), tuned for a vehicle of 1440 kg "
        r"\(this one: 13\.5 kg, 107x lighter\)$"
    )
    noted = dict(m.groups() for m in map(pattern.match, proc.stderr.splitlines()) if m)
    assert noted["sensors.optical.outlier_size_m"] == "3.0"
    given = scenario_mapping(BLUEROV2)
    settings = load_scenario(BLUEROV2).settings
    expected = {
        key for key in PAPER_SCALED
        if not _stated(given, key) and _resolved(settings, key) is not None
    }  # fmt: skip
    assert set(noted) == expected
    for key in ("mission.hover_offset_m", "mission.success_xy_m", "metrics.position_m"):
        assert _stated(given, key) and key not in noted


def test_a_vehicle_within_ten_times_the_papers_mass_gets_no_scale_notes():
    settings = load_scenario(PAPER).settings
    assert scale_notes(settings, {}, 144.0, 1440.0) == []  # 10x: not more
    assert scale_notes(settings, {}, 14400.0, 1440.0) == []
    lighter = scale_notes(settings, {}, 143.0, 1440.0)
    assert "mission.hover_offset_m left to its default 2.0, tuned for a vehicle of 1440 kg " \
        "(this one: 143 kg, 10x lighter)" in lighter  # fmt: skip
    heavier = scale_notes(settings, {}, 30000.0, 1440.0)
    assert heavier and all(line.endswith("(this one: 30000 kg, 21x heavier)") for line in heavier)


def test_every_paper_scaled_key_is_a_setting_check_prints(tmp_path):
    """PAPER_SCALED names existing settings: each is one of the keys `check` prints for a
    scenario that has every optional block (a traditional MPC, Bryson weights)."""
    data = scenario_mapping(BLUEROV2)
    for phase in data["mpc"]["phases"].values():
        phase["weights"] = {"kind": "bryson"}
    data["controllers"]["mpc"] = data["mpc"]
    data["vehicle"] = str(ROOT / "models" / "bluerov2_heavy.yaml")
    data["mothership"] = str(ROOT / "models" / "bluerov2_station.yaml")
    path = tmp_path / "full.yaml"
    path.write_text(yaml.safe_dump(data))
    settings = load_scenario(path).settings
    items = list(settings_items(settings, data))
    assert len(items) == len(resolved_lines(settings, data))  # one printed line per item
    assert PAPER_SCALED <= {key for key, _, _ in items}


def test_a_value_derived_from_the_vehicle_is_printed_as_such():
    """`max_force: vehicle` on the BlueROV2 Heavy: surge through four 45-degree T200s that
    reach 39.9 N in either direction, 4 x 39.9 / sqrt(2) N; heave through four vertical
    ones, 4 x 39.9 N."""
    proc = _check(BLUEROV2)
    assert proc.returncode == 0, proc.stderr
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.strip().startswith("max_force:")]
    assert line.endswith("  # from the vehicle")
    forces = yaml.safe_load(line.split("#")[0].split(":", 1)[1])
    assert forces[0] == pytest.approx(4 * 39.9 / math.sqrt(2), rel=1e-12)
    assert forces[2] == pytest.approx(4 * 39.9, rel=1e-12)
    # max_force, the six PID gains (`vehicle`) and each phase's Bryson weights
    assert ", 9 from the vehicle" in proc.stderr
    weights = [ln for ln in proc.stdout.splitlines() if ln.strip().startswith("resolved:")]
    assert len(weights) == 2 and all(ln.endswith("# from the vehicle") for ln in weights)


def test_derived_entries_replace_a_setting_or_extend_its_block():
    @dataclasses.dataclass(frozen=True)
    class Inner:
        a: float = 1.0

    @dataclasses.dataclass(frozen=True)
    class Outer:
        inner: Inner = dataclasses.field(default_factory=Inner)
        b: str = "vehicle"

    derived = {"b": "[1.5, 2.0]", "inner.weights": "[3.0]"}
    assert resolved_lines(Outer(), {"inner": {"a": 1.0}, "b": "vehicle"}, derived=derived) == [
        "inner:", "  a: 1.0", "  weights: [3.0]  # from the vehicle",
        "b: [1.5, 2.0]  # from the vehicle",
    ]  # fmt: skip


@pytest.mark.parametrize("path", [PAPER, ROOT / "configs" / "montecarlo_table3.yaml", BLUEROV2])
def test_the_shipped_scenarios_state_their_mission_geometry_and_metric_band(path):
    """Every mission length and speed and the metric position band are in the file, so a
    reader sees the numbers (the paper's equal the code defaults: its run is unchanged)."""
    given = scenario_mapping(path)
    scaled = [k for k in PAPER_SCALED if k.startswith(("mission.", "metrics."))]
    assert len(scaled) == 16
    assert [k for k in scaled if not _stated(given, k)] == []


def _loaded(tmp_path, edit):
    """(warnings, None) of the paper scenario edited by `edit`, or (None, the error line)."""
    from uuv_casadi.errors import ConfigError

    try:
        return load_scenario(scenario_variant(tmp_path, edit)).warnings, None
    except ConfigError as exc:
        return None, str(exc)


def _prescribed(**motion):
    return lambda d: d["simulation"]["mothership_motion"]["prescribed"].update(motion)


def test_a_current_no_thrust_can_hold_is_refused_with_the_numbers(tmp_path):
    """Issue 32: a 25 kn current passed `check` silently. 25 kn = 12.86 m/s; the paper
    vehicle's top surge speed at full thrust, from 2 x 600 N against |X_u| u + |X_uu| u^2,
    is 2.80 m/s (docs/model.md's table): 4.6 x."""
    from uuv_casadi.model.derived import summary
    from uuv_casadi.model.vehicle import load_vehicle
    from uuv_casadi.scenario.plausibility import top_horizontal_speed

    vehicle = load_vehicle(ROOT / "models" / "han2025_uuv.yaml")
    top = summary(vehicle)["max_speed"]["u"]
    assert top_horizontal_speed(vehicle) == (pytest.approx(top), "u")
    assert top == pytest.approx(2.80, abs=0.005)
    warnings, error = _loaded(tmp_path, lambda d: d["simulation"]["current"].update(speed_kn=25))
    assert (
        warnings is None
        and "simulation.current: a current of 12.9 m/s (25 kn) cannot be held" in error
    )
    assert "4.6 x the vehicle's top speed at full thrust, 2.8 m/s (u" in error
    assert _loaded(tmp_path, lambda d: d["simulation"]["current"].update(speed_kn=1.0)) == (
        (),
        None,
    )


def test_a_current_held_only_without_its_variation_is_a_warning(tmp_path):
    def gusty(d):
        d["simulation"]["current"].update(speed_kn=5.0, direction_deg=225)  # against the ship
        d["simulation"]["current"]["variation"] = {"sigma_m_s": 0.3, "time_constant_s": 60.0}

    warnings, error = _loaded(tmp_path, gusty)
    assert error is None and len(warnings) == 1
    assert "simulation.current: a current of 2.57 m/s (5 kn) with its variation" in warnings[0]


def test_a_station_beyond_every_guidance_range_is_refused(tmp_path):
    """Issue 32: a station 3 km away, beyond the USBL's 2 km, passed `check`; the run then
    flew 2 minutes and ended guidance_lost. The transponder 1.1 m above the fork root."""
    warnings, error = _loaded(tmp_path, _prescribed(x="3000 + 0.0082*t"))
    assert warnings is None and "simulation.uuv_start.position_m: the mother ship's " \
        "transponder is 3000 m from the start" in error  # fmt: skip
    assert "beyond sensors.usbl.max_range_m = 2000 m (the camera's 15 m)" in error


def test_a_station_out_of_range_at_the_start_that_comes_closer_is_a_warning(tmp_path):
    """2500 m away closing at 2 m/s: within 2000 m from t = 250 s (sampled each second)."""
    warnings, error = _loaded(tmp_path, _prescribed(x="2500 - 2*t"))
    assert error is None and len(warnings) == 1
    assert "is 2500 m from the start" in warnings[0] and "(t = 251 s)" in warnings[0]


def test_a_thruster_outside_the_stated_hull_is_a_warning_check_prints(tmp_path):
    """The paper vehicle is 5 m long: a thruster at x = -4 m lies beyond its stern (-2.5 m)
    but within the size bound a load refuses beyond (5 m)."""
    data = yaml.safe_load((ROOT / "models" / "han2025_uuv.yaml").read_text())
    data["thrusters"]["units"][0]["position_m"] = [-4.0, 0.0, 0.0]
    vehicle = tmp_path / "stretched.yaml"
    vehicle.write_text(yaml.safe_dump(data))
    scenario = scenario_variant(tmp_path, lambda d: None)
    text = scenario.read_text().replace(str(ROOT / "models" / "han2025_uuv.yaml"), str(vehicle))
    scenario.write_text(text)
    proc = _check(scenario)
    assert proc.returncode == 0, proc.stderr
    assert f"warning: {vehicle}: thrusters.units[0].position_m: thruster T1 at x = -4 m" in (
        proc.stderr
    )
    assert "length_m 5 m (|x| <= 2.5 m)" in proc.stderr
