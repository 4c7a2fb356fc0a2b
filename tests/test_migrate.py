"""Config evolution: the schema version, every renamed key read as its replacement (with a
one-line deprecation) or refused under ``schema: 2``, ``uuv-casadi migrate``, unknown-key
messages in full, and every configuration file the repository has shipped in its history
loading (directly and after migrate, to the same settings)."""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
import subprocess
import tarfile
import warnings
from pathlib import Path

import pytest
import yaml

from uuv_casadi.cli import main
from uuv_casadi.config import SCHEMA_VERSION
from uuv_casadi.errors import ConfigError
from uuv_casadi.migrations import ConfigDeprecationWarning, FileKind
from uuv_casadi.model.mothership import load_mothership
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.rewrite import guess_kind, migrate_file
from uuv_casadi.scenario import ScenarioFile, load_scenario
from uuv_casadi.scenario.examples import example_files
from uuv_casadi.simulation.step_response import load_step_test

from .conftest import PAPER, ROOT

PAPER_TEXT = PAPER.read_text()
#: The weights of the paper's long phase as the first release wrote them (78747fe).
OLD_LONG = (
    "      output_weights: [1.0, 1.0, 1.0, 10.0, 50.0]   # x, y, z, theta, psi\n"
    "      move_weight: 0.0007  # paper: r_w\n"
)
NEW_LONG = "      weights: {kind: raw, raw: {outputs: [1.0, 1.0, 1.0, 10.0, 50.0], move: 0.0007}}\n"


def _paper_with(tmp_path: Path, long_weights: str, schema: str = "", name: str = "s.yaml") -> Path:
    """The paper scenario in `tmp_path` (models/ beside it, as shipped) with the long phase's
    weights written as `long_weights` and an optional schema line."""
    shutil.copytree(ROOT / "models", tmp_path / "models", dirs_exist_ok=True)
    lines = PAPER_TEXT.splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.split("#")[0].strip() == "weights:")
    end = start + 1
    while lines[end].startswith("        "):  # the block under the phase's weights
        end += 1
    text = "".join(lines[:start]) + long_weights + "".join(lines[end:])
    text = text.replace("schema: 2\n", "")
    path = tmp_path / "configs" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(schema + text)
    return path


def _strict_load(path: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigDeprecationWarning)
        return load_scenario(path)


def test_old_weight_keys_read_as_raw_weights_with_one_note_each(tmp_path):
    """The first release's output_weights / move_weight: the same phase as the raw block
    today's form states, and one warning per key naming its replacement."""
    old = _paper_with(tmp_path, OLD_LONG, name="old.yaml")
    new = _paper_with(tmp_path, NEW_LONG, name="new.yaml")
    with pytest.warns(ConfigDeprecationWarning) as caught:
        migrated = load_scenario(old)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2
    assert (
        "mpc.phases.long.output_weights: renamed to mpc.phases.long.weights.raw.outputs"
        in (messages[0])
    )
    assert (
        "mpc.phases.long.move_weight: renamed to mpc.phases.long.weights.raw.move" in (messages[1])
    )
    assert all("uuv-casadi migrate" in m and "\n" not in m for m in messages)
    assert migrated.settings == _strict_load(new).settings


def test_old_weight_keys_under_the_comparison_mpc(tmp_path):
    """The traditional MPC's phases (controllers.mpc), written in flow style."""
    path = _paper_with(tmp_path, NEW_LONG)
    comparison = (
        "controllers:\n  mpc:\n    phases:\n"
        "      long: {dt: 0.25, hold: foh, output_weights: [1, 1, 1, 10, 50], move_weight: 0.001}\n"
        "      short: {dt: 0.1, hold: zoh, move_weight: 0.002, output_weights: [1, 1, 1, 10, 50]}\n"
    )
    path.write_text(path.read_text().replace("controllers:\n", comparison, 1))
    with pytest.warns(ConfigDeprecationWarning) as caught:
        scenario = load_scenario(path)
    notes = [str(w.message) for w in caught]
    assert len(notes) == 4
    assert any("controllers.mpc.phases.short.move_weight: renamed" in n for n in notes)
    mpc = scenario.settings.controllers.mpc
    assert mpc is not None
    short = next(spec for phase, spec in mpc.phases.items() if phase.value == "short")
    assert short.weights.raw.move == 0.002 and short.weights.raw.outputs == (1, 1, 1, 10, 50)


def test_weights_left_out_in_an_old_file_are_its_old_defaults(tmp_path):
    """Before schema 2 a phase's weight left out was PhaseSpec's default (the paper's raw
    numbers, git show 4c9e45f:uuv_casadi/formulation/phase.py); in a file of that form
    without a base they are stated, whatever Bryson's rule would give today."""
    path = _paper_with(tmp_path, "      move_weight: 0.001\n")
    lines = path.read_text().splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.split("#")[0].strip() == "weights:")
    end = start + 1
    while lines[end].startswith("        "):
        end += 1
    path.write_text("".join(lines[:start] + lines[end:]))  # the short phase's weights too
    with pytest.warns(ConfigDeprecationWarning) as caught:
        scenario = load_scenario(path)
    notes = " ".join(str(w.message) for w in caught)
    assert "mpc.phases.long.output_weights: left out, its default until then" in notes
    assert "mpc.phases.short.move_weight: left out, its default until then (0.0007)" in notes
    long, short = (scenario.mpc.phases[p].weights.raw for p in sorted(scenario.mpc.phases))
    assert (long.outputs, long.move) == ((1.0, 1.0, 1.0, 10.0, 50.0), 0.001)
    assert (short.outputs, short.move) == ((1.0, 1.0, 1.0, 10.0, 50.0), 0.0007)
    migrated = migrate_file(path)
    assert migrated.comments_kept and "# the default before schema 2" in migrated.text
    written = path.with_name("written.yaml")
    written.write_text(migrated.text)
    assert _strict_load(written).settings == scenario.settings


def test_old_keys_refused_in_a_file_that_states_the_current_schema(tmp_path):
    path = _paper_with(tmp_path, OLD_LONG, schema=f"schema: {SCHEMA_VERSION}\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    message = str(err.value)
    assert "mpc.phases.long.output_weights: renamed to mpc.phases.long.weights.raw.outputs" in (
        message
    )
    assert f"uuv-casadi migrate {path} --in-place" in message


def test_a_file_that_states_schema_1_is_read_as_one_without_a_schema(tmp_path):
    path = _paper_with(tmp_path, OLD_LONG, schema="schema: 1\n")
    with pytest.warns(ConfigDeprecationWarning, match="renamed to"):
        stated = load_scenario(path)
    with pytest.warns(ConfigDeprecationWarning, match="renamed to"):
        assert stated.settings == load_scenario(_paper_with(tmp_path, OLD_LONG, name="t")).settings


def test_old_and_new_weights_together_are_refused(tmp_path):
    path = _paper_with(tmp_path, OLD_LONG + NEW_LONG)
    with pytest.raises(ConfigError, match=r"long\.output_weights: renamed .* keep one"):
        load_scenario(path)


@pytest.mark.parametrize(
    ("schema", "message"),
    [("3", r"schema: expected a schema version 1\.\.2 .*got 3"), ("two", "got 'two'"),
     ("true", "got True"), ("2.0", "got 2.0")],
)  # fmt: skip
def test_schema_versions_this_package_cannot_read(tmp_path, schema, message):
    path = _paper_with(tmp_path, NEW_LONG, schema=f"schema: {schema}\n")
    with pytest.raises(ConfigError, match=message):
        load_scenario(path)


def _old_step_test(folder: Path, section: str) -> Path:
    """The step-test form before schema 2 (e2d6931): a vehicle and a step_test section."""
    path = folder / "step_old.yaml"
    path.write_text(f"vehicle: ../models/han2025_uuv.yaml\nstep_test:\n{section}")
    return path


def test_old_step_test_form_reads_as_the_shipped_step_test(tmp_path):
    """The old form beside the paper scenario, its steps left to the old defaults: the same
    test as today's configs/step_test.yaml (base: paper_docking.yaml, steps stated)."""
    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    shutil.copytree(ROOT / "models", tmp_path / "models")
    shipped = yaml.safe_load((ROOT / "configs" / "step_test.yaml").read_text())["step_test"]
    assert shipped["start_m"] == [0.0, 0.0, 9.0] and shipped["step_m"] == [3.0, 3.0, 1.5]
    rest = {k: v for k, v in shipped.items() if k not in ("start_m", "step_m")}
    section = "".join(f"  {line}\n" for line in yaml.safe_dump(rest).splitlines())
    old = _old_step_test(tmp_path / "configs", section)
    with pytest.warns(ConfigDeprecationWarning) as caught:
        test = load_step_test(old)
    notes = [str(w.message) for w in caught]
    assert any("step_test: became a scenario (base: paper_docking.yaml)" in n for n in notes)
    assert any("step_test.start_m: became required (its old default [0.0, 0.0, 9.0]" in n
               for n in notes)  # fmt: skip
    assert test == load_step_test(tmp_path / "configs" / "step_test.yaml")


def test_old_step_test_form_without_the_paper_scenario_names_the_base_to_write(tmp_path):
    old = _old_step_test(tmp_path, "  duration_s: 60\n")
    with pytest.raises(ConfigError, match=r"step_test: a step-test file is a scenario .*base:"):
        load_step_test(old)


def test_unknown_key_lists_every_allowed_key_and_the_closest(tmp_path):
    path = _paper_with(tmp_path, NEW_LONG)
    path.write_text(path.read_text().replace("vehicle:", "vehicel:", 1))
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    message = str(err.value)
    assert "vehicel: unknown key (did you mean 'vehicle'? allowed: " in message
    allowed = message.split("allowed: ", 1)[1].rstrip(")").split(", ")
    assert allowed == sorted(f.name for f in dataclasses.fields(ScenarioFile))
    assert "..." not in message and "\u2026" not in message


def test_migrate_prints_the_current_form_with_comments(tmp_path, capsys):
    old = _paper_with(tmp_path, OLD_LONG)
    before = old.read_text()
    assert main(["migrate", str(old)]) == 0
    out, err = capsys.readouterr()
    assert old.read_text() == before  # stdout only
    assert out.splitlines()[2] == f"schema: {SCHEMA_VERSION}"  # after the leading comments
    assert "          move: 0.0007  # paper: r_w" in out.splitlines()
    assert err.count("migrated mpc.phases.long.") == 2
    written = tmp_path / "configs" / "written.yaml"
    written.write_text(out)
    assert _strict_load(written).settings == _strict_load(_paper_with(tmp_path, NEW_LONG)).settings


def test_migrate_in_place_keeps_a_backup_and_then_has_nothing_to_do(tmp_path, capsys):
    old = _paper_with(tmp_path, OLD_LONG)
    before = old.read_bytes()
    assert main(["migrate", str(old), "--in-place"]) == 0
    assert Path(f"{old}.bak").read_bytes() == before
    assert old.read_text() == migrate_file(Path(f"{old}.bak")).text
    _strict_load(old)  # no deprecation left
    assert yaml.safe_load(old.read_text())["schema"] == SCHEMA_VERSION
    capsys.readouterr()
    assert main(["migrate", str(old), "--in-place"]) == 0
    assert "already at the current schema; unchanged" in capsys.readouterr().out


def test_migrate_writes_a_flow_style_file_whole_and_says_so(tmp_path, capsys):
    path = _paper_with(tmp_path, "")
    data = yaml.safe_load(path.read_text())
    long = data["mpc"]["phases"]["long"]
    long.pop("weights", None)
    long.update(output_weights=[1.0, 1.0, 1.0, 10.0, 50.0], move_weight=0.0007)
    path.write_text(json.dumps(data))  # JSON: YAML in flow style throughout
    assert main(["migrate", str(path), "--in-place"]) == 0
    assert "its comments are not kept" in capsys.readouterr().err
    reference = _strict_load(_paper_with(tmp_path, NEW_LONG, name="reference.yaml"))
    assert _strict_load(path).settings == reference.settings


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda d: d / "missing.yaml", "cannot read file"),
        (lambda d: (d / "bad.yaml").write_text("a: [1\n") and d / "bad.yaml", "malformed YAML"),
        (lambda d: (d / "new.yaml").write_text("schema: 9\n") and d / "new.yaml", "schema: exp"),
    ],
)
def test_migrate_bad_input_is_one_line_and_exit_2(tmp_path, capsys, setup, message):
    path = setup(tmp_path)
    assert main(["migrate", str(path), "--in-place"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uuv-casadi: error: ") and message in err


def test_migrate_in_place_refuses_a_link(tmp_path, capsys):
    target = _paper_with(tmp_path, OLD_LONG)
    link = tmp_path / "link.yaml"
    link.symlink_to(target)
    assert main(["migrate", str(link), "--in-place"]) == 2
    assert "is a symbolic link" in capsys.readouterr().err
    assert not Path(f"{target}.bak").exists()


def test_check_prints_each_deprecation_once_as_a_warning_line(tmp_path, capsys):
    old = _paper_with(tmp_path, OLD_LONG)
    assert main(["check", str(old)]) == 0
    warned = [line for line in capsys.readouterr().err.splitlines() if "renamed to" in line]
    assert len(warned) == 2 and all(line.startswith("warning: ") for line in warned)


def test_shipped_files_state_the_current_schema_and_load_without_a_note():
    """What `uuv-casadi examples` writes is today's form, versioned."""
    for relative, path in example_files().items():
        data = yaml.safe_load(path.read_text())
        assert data.get("schema") == SCHEMA_VERSION, relative
        assert migrate_file(path).changes == (), relative
        kind = guess_kind(data)
        loader = {FileKind.VEHICLE: load_vehicle, FileKind.MOTHERSHIP: load_mothership}
        if relative.parts[0] == "models":
            loader[kind](path)  # told apart by its keys, and loads as what it was told to be
        else:
            assert kind is FileKind.SCENARIO, relative


# --- every configuration file the repository has shipped --------------------------------


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, check=False)


def _history() -> list[str]:
    """Every commit that changed a file under configs/ or models/, oldest first; skips the
    test outside a git checkout with its history."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the shipped configs' history is not available")
    log = _git("log", "--reverse", "--format=%H", "--", "configs", "models")
    commits = log.stdout.decode().split()
    if log.returncode != 0 or len(commits) < 2:
        pytest.skip("the checkout has no history of configs/ (a shallow clone?)")
    return commits


def _tree_at(commit: str, out: Path) -> None:
    """configs/ as of `commit` under `out`, today's models/ beside it, the commit's model
    files under out/old_models."""
    top = _git("ls-tree", "--name-only", commit).stdout.decode().split()
    folders = [name for name in ("configs", "models") if name in top]
    archive = _git("archive", "--format=tar", commit, "--", *folders)
    assert archive.returncode == 0, archive.stderr
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        for member in tar.getmembers():
            if member.isfile() and member.name.endswith(".yaml"):
                target = out / member.name.replace("models/", "old_models/", 1)
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(tar.extractfile(member).read())
    shutil.copytree(ROOT / "models", out / "models")


def _load(path: Path):
    """What a command loads from `path`: a step test, a scenario or a parameter file."""
    data = yaml.safe_load(path.read_text())
    if path.parent.name == "old_models":
        kind = guess_kind(data)
        return (load_vehicle if kind is FileKind.VEHICLE else load_mothership)(path)
    if "step_test" in data:
        return load_step_test(path)
    scenario = load_scenario(path)
    return scenario.settings, scenario.vehicle, scenario.mothership


def test_every_shipped_config_loads_directly_and_after_migrate(tmp_path):
    """Each version of each file under configs/ and models/ in the history, in the tree of
    the commit that first shipped it: it loads as it was written (old keys read with a
    note); `migrate` writes it in today's form, and a file it changes then loads with no
    note left to the same settings."""
    seen: set[tuple[str, bytes]] = set()
    loaded = changed = 0
    for commit in _history():
        tree, migrated = tmp_path / commit[:10] / "as_shipped", tmp_path / commit[:10] / "migrated"
        _tree_at(commit, tree)
        shutil.copytree(tree, migrated)
        fresh = []
        for path in sorted(p for p in tree.rglob("*.yaml") if p.parent.name != "models"):
            result = migrate_file(path)
            (migrated / path.relative_to(tree)).write_text(result.text)
            key = (str(path.relative_to(tree)), path.read_bytes())
            if key not in seen:
                seen.add(key)
                fresh.append((path, bool(result.changes)))
        for path, changes in fresh:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConfigDeprecationWarning)
                as_shipped = _load(path)
            loaded += 1
            if changes or path.parent.name == "old_models":
                with warnings.catch_warnings():
                    warnings.simplefilter("error", ConfigDeprecationWarning)
                    again = _load(migrated / path.relative_to(tree))
                assert again == as_shipped, (commit, path)
                changed += 1
    assert loaded >= 40 and changed >= 12  # every version of ~25 files; the old forms


def _historical_scenarios(tmp_path: Path) -> list[tuple[str, Path]]:
    """(commit, path) of each distinct version of each scenario file the history shipped
    (step tests and parameter files aside), migrated in the tree of the commit that first
    shipped it."""
    seen: set[tuple[str, bytes]] = set()
    out = []
    for commit in _history():
        tree = tmp_path / commit[:10]
        _tree_at(commit, tree)
        for path in sorted(tree.rglob("*.yaml")):
            if path.parent.name in ("models", "old_models"):
                continue
            key = (str(path.relative_to(tree)), path.read_bytes())
            if key in seen or "step_test" in yaml.safe_load(key[1]):
                path.write_text(migrate_file(path).text)  # a base of another file
                continue
            seen.add(key)
            path.write_text(migrate_file(path).text)
            out.append((commit[:10], path))
    return out


@pytest.mark.slow
def test_every_historical_scenario_flies_10_s_after_migrate(tmp_path, capsys):
    """Each version of each scenario file in the history, migrated and laid under a 10 s
    layer: the PID flies it through 10 s of simulation without an error (the mission does
    not dock in 10 s: exit 3, timeout / not docked)."""
    scenarios = _historical_scenarios(tmp_path)
    assert len(scenarios) >= 20
    flown: set[str] = set()  # versions that differ only in text load to the same scenario
    for n, (commit, path) in enumerate(scenarios):
        with warnings.catch_warnings():
            warnings.simplefilter("error", ConfigDeprecationWarning)
            loaded = load_scenario(path)
        same = repr((loaded.settings, loaded.vehicle, loaded.mothership))
        if same in flown:
            continue
        flown.add(same)
        layer = path.with_name(f"ten_seconds_{path.stem}.yaml")
        # campaign: null: a campaign's fault window may lie past 10 s (refused at load)
        layer.write_text(f"base: {path.name}\nsimulation: {{duration_s: 10}}\ncampaign: null\n")
        out = tmp_path / f"run{n}"
        with warnings.catch_warnings():
            warnings.simplefilter("error", ConfigDeprecationWarning)
            code = main(["run", str(layer), "--controller", "pid", "--out", str(out),
                         "--quiet", "--no-mcap"])  # fmt: skip
        where = f"{commit}:{path.name}"
        assert code == 3, (where, capsys.readouterr().err)
        metrics = json.loads((out / "metrics.json").read_text())
        last_period = 10.0 - 0.1  # the PID's last 0.1 s period starts at 9.9 s
        assert metrics["simulated_s"] >= last_period - 1e-9 and not metrics.get("error"), where
        assert metrics["failure_cause"] in ("timeout", "not_docked"), (where, metrics)
    assert len(flown) >= 10
