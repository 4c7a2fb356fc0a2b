"""The package as pyproject builds it: every subpackage listed, the data folders mapped in
whole (so `sil_key` hashes the same templates wherever uuv_casadi is installed),
`uuv-casadi examples` and `uuv-casadi --version`. scripts/check_wheel.sh builds and installs
the wheel itself."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

import uuv_casadi
from uuv_casadi import data_folder
from uuv_casadi.cli import main
from uuv_casadi.codegen.generate import TEMPLATES_PACKAGE, template_files, templates_dir
from uuv_casadi.errors import UserError
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.examples import EXAMPLE_PACKAGES, example_files, write_examples

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def setuptools_config() -> dict:
    tomllib = pytest.importorskip("tomllib")
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_package_is_listed(setuptools_config):
    """pyproject lists its packages (a found list cannot hold the mapped data folders): it
    must name every code package of the tree, and the data packages at their folders."""
    code = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "uuv_casadi").rglob("__init__.py")
    }
    mapped = setuptools_config["package-dir"]
    assert set(setuptools_config["packages"]) == code | set(mapped)
    assert set(mapped) == {TEMPLATES_PACKAGE, *EXAMPLE_PACKAGES.values()}
    for package, folder in mapped.items():
        assert data_folder(package) == ROOT / folder  # this checkout's editable install


def test_package_data_is_every_data_file(setuptools_config):
    """The package-data globs select exactly what the code reads: every template
    (`template_files`, which `sil_key` hashes) and every example file."""
    globs = setuptools_config["package-data"]

    def shipped(package: str) -> set[Path]:
        root = data_folder(package)
        return {p.relative_to(root) for g in globs[package] for p in root.glob(g) if p.is_file()}

    assert shipped(TEMPLATES_PACKAGE) == set(template_files())
    assert {"Makefile.in", "controller/uuv_sil.c", "firmware/Makefile.in"} <= {
        str(p) for p in template_files()
    }
    for folder, package in EXAMPLE_PACKAGES.items():
        ours = {p.relative_to(folder) for p in example_files() if p.parts[0] == folder}
        assert shipped(package) == ours and ours
    assert templates_dir() == ROOT / "codegen" / "templates"


def test_examples_are_written_and_resolve(tmp_path, capsys):
    assert main(["examples", str(tmp_path / "ex")]) == 0
    assert f"wrote {len(example_files())} files" in capsys.readouterr().out
    for relative in example_files():
        assert (tmp_path / "ex" / relative).read_bytes() == (ROOT / relative).read_bytes()
    scenario = load_scenario(tmp_path / "ex" / "configs" / "scenarios" / "abeam.yaml")
    assert scenario.vehicle_path == tmp_path / "ex" / "models" / "han2025_uuv.yaml"
    assert scenario.mothership_path == tmp_path / "ex" / "models" / "mothership.yaml"


def test_examples_refuse_to_overwrite_unless_forced(tmp_path, capsys):
    target = tmp_path / "configs" / "scenarios" / "abeam.yaml"
    target.parent.mkdir(parents=True)
    target.write_text("mine\n")
    assert main(["examples", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"uuv-casadi: error: {target} exists; pass --force to overwrite it\n"
    assert target.read_text() == "mine\n" and not (tmp_path / "models").exists()
    written = write_examples(tmp_path, force=True)
    assert target in written
    assert target.read_bytes() == (ROOT / "configs" / "scenarios" / "abeam.yaml").read_bytes()
    (tmp_path / "models" / "mothership.yaml").unlink()
    (tmp_path / "models" / "mothership.yaml").mkdir()
    with pytest.raises(UserError, match=r"^cannot write .*mothership\.yaml: "):
        write_examples(tmp_path, force=True)


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out == f"uuv-casadi {uuv_casadi.__version__}\n"


def test_shipped_files_resolve_in_the_wheel_layout(setuptools_config):
    """A wheel installs package `a.b.c` at `a/b/c`: every path a shipped config names
    (`base:`, `vehicle:`, `mothership:`, relative to its file) must land on a shipped file
    there too, not only in the checkout (issue 32: the wheel's `bench` read
    `uuv_casadi/models/han2025_uuv.yaml`, which it does not install)."""
    yaml = pytest.importorskip("yaml")
    installed: dict[Path, Path] = {}  # wheel-relative path -> checkout file
    for package, folder in setuptools_config["package-dir"].items():
        where = Path(*package.split("."))
        for pattern in setuptools_config["package-data"][package]:
            for path in (ROOT / folder).glob(pattern):
                installed[where / path.relative_to(ROOT / folder)] = path
    configs = [p for p in installed if p.parts[:3] == ("uuv_casadi", "examples", "configs")]
    assert len(configs) == len(list((ROOT / "configs").rglob("*.yaml")))
    named = 0
    for config in configs:
        mapping = yaml.safe_load(installed[config].read_text())
        for key in ("base", "vehicle", "mothership"):
            if key in mapping:
                target = Path(os.path.normpath(config.parent / mapping[key]))
                assert target in installed, f"{config}: {key}: {mapping[key]} is not shipped"
                named += 1
    assert named >= len(configs)  # every config names its base or its vehicle


@pytest.fixture
def flown(monkeypatch) -> list:
    """`suite`'s scenario arguments as `run_suite` receives them (nothing is flown)."""
    import uuv_casadi.campaign.suite as suite

    calls: list = []
    monkeypatch.setattr(
        suite, "run_suite", lambda scenarios, *a, **k: calls.append(scenarios) or []
    )
    return calls


def test_suite_without_files_flies_the_shipped_suite_from_an_empty_folder(
    tmp_path, monkeypatch, capsys, flown
):
    """From a folder with no configs/scenarios/ (an installed package's first run), `suite`
    flies the shipped scenarios and says so in one stderr line; the old default was a
    `configs/scenarios` relative to the current folder, which is not there."""
    monkeypatch.chdir(tmp_path)
    assert main(["suite", "--out", str(tmp_path / "out")]) == 0
    shipped = data_folder(EXAMPLE_PACKAGES["configs"]) / "scenarios"
    assert flown == [[shipped]]
    assert sorted(p.name for p in shipped.glob("*.yaml")) == sorted(
        p.name for p in (ROOT / "configs" / "scenarios").glob("*.yaml")
    )
    err = capsys.readouterr().err
    assert err == (
        f"suite: no configs/scenarios/ here; flying the shipped suite ({shipped}); "
        "`uuv-casadi examples DIR` writes it out to edit\n"
    )


def test_suite_without_files_prefers_the_folders_own_scenarios(tmp_path, monkeypatch, flown):
    """A folder with its own configs/scenarios/ (a checkout, `uuv-casadi examples .`) flies
    those, silently; files given on the command line are flown as given."""
    (tmp_path / "configs" / "scenarios").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    assert main(["suite", "--out", "out", "--quiet"]) == 0
    assert main(["suite", "a.yaml", "--out", "out", "--quiet"]) == 0
    assert flown == [[Path("configs/scenarios")], ["a.yaml"]]


def test_the_sdist_carries_the_docs(tmp_path):
    """The sdist (setuptools' build_sdist, as `python -m build` calls it) holds every page
    of docs/ and every docs page the README links to (issue 32: it carried none)."""
    source = tmp_path / "source"  # a copy: no egg-info of an earlier build to list files
    for name in ("pyproject.toml", "MANIFEST.in", "README.md"):
        if (ROOT / name).exists():
            source.mkdir(exist_ok=True)
            shutil.copy(ROOT / name, source / name)
    for name in ("uuv_casadi", "configs", "models", "codegen", "docs"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    build = "import setuptools.build_meta as b, sys; print(b.build_sdist(sys.argv[1]))"
    done = subprocess.run(
        [sys.executable, "-c", build, str(tmp_path)], cwd=source, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    name = done.stdout.strip().splitlines()[-1]
    with tarfile.open(tmp_path / name) as sdist:
        members = {Path(*Path(m).parts[1:]) for m in sdist.getnames()}
    pages = {p.relative_to(ROOT) for p in (ROOT / "docs").glob("*.md")}
    assert pages and pages <= members
    linked = set(re.findall(r"\]\((docs/[\w.-]+\.md)", (ROOT / "README.md").read_text()))
    assert linked and {Path(p) for p in linked} <= members
    assert {Path("README.md"), Path("configs/paper_docking.yaml")} <= members


def test_readme_is_the_short_front_page():
    """The README (the package's long description, pyproject's `readme`) stays within 250
    lines and keeps what a newcomer needs first: the two fresh-machine commands, the
    results, the CLI reference, the documentation index (with the paper's page) and the
    layout; detail lives in docs/."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    for heading in ("Fresh machine: two commands", "Results", "CLI at a glance"):
        assert heading in headings
    assert {"Documentation", "Repository layout"} <= set(headings)
    assert "pip install -e . && uuv-casadi run configs/paper_docking.yaml" in text
    assert "pip install -e '.[test]' && python -m pytest -q" in text
    assert "(docs/paper.md)" in text and "(docs/architecture.md)" in text


def test_paper_references_name_sections_of_docs_paper_md():
    """Code, configs and docs cite the paper through docs/paper.md (the top-level file they
    cited before was never in the repository), and every section they cite
    (`docs/paper.md §8`, `§6-§7`) exists."""
    sections = {
        int(n) for n in re.findall(r"^## (\d+)\. ", (ROOT / "docs" / "paper.md").read_text(), re.M)
    }
    assert sections == set(range(1, 11))
    files = [ROOT / "README.md"] + [
        p
        for folder in ("uuv_casadi", "configs", "models", "tests", "docs", "scripts")
        for p in (ROOT / folder).rglob("*")
        if p.suffix in {".py", ".md", ".yaml", ".sh"} and "__pycache__" not in p.parts
    ]
    cited = set()
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert "PAPER" + ".md" not in text, f"{path.relative_to(ROOT)} cites the missing file"
        for refs in re.findall(r"paper\.md(?:\]\([^)]*\))?((?:[ ,\-–]*§\d+)+)", text):
            cited |= {int(n) for n in re.findall(r"§(\d+)", refs)}
    assert cited and cited <= sections


def test_the_shipped_defaults_load_in_an_installed_layout(tmp_path, setuptools_config):
    """The package laid out as the wheel installs it (each package at its dotted path, the
    data per package-data; no checkout around it), imported from there in a fresh process
    run from an empty folder: the defaults of `bench`, `steptest` and `suite` load with the
    models they name (issue 32: `.../uuv_casadi/models/han2025_uuv.yaml: cannot read
    file`)."""
    site = tmp_path / "site"
    shutil.copytree(
        ROOT / "uuv_casadi", site / "uuv_casadi", ignore=shutil.ignore_patterns("__pycache__")
    )
    for package, folder in setuptools_config["package-dir"].items():
        where = site.joinpath(*package.split("."))
        for pattern in [*setuptools_config["package-data"][package], "__init__.py"]:
            for path in (ROOT / folder).glob(pattern):
                (where / path.relative_to(ROOT / folder)).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(path, where / path.relative_to(ROOT / folder))
    script = """
import sys
sys.path.insert(0, sys.argv[1])
import uuv_casadi
assert uuv_casadi.__file__.startswith(sys.argv[1]), uuv_casadi.__file__
from uuv_casadi.campaign.command import _default_suite
from uuv_casadi.campaign.suite import suite_files
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.examples import shipped_config
from uuv_casadi.simulation.step_response import load_step_test
paper = load_scenario(shipped_config("paper_docking.yaml"))
print(paper.vehicle_path.relative_to(sys.argv[1]))
load_step_test(shipped_config("step_test.yaml"))
files = suite_files(_default_suite(quiet=True))
for path in files:
    load_scenario(path)
print(len(files))
"""
    (tmp_path / "empty").mkdir()
    done = subprocess.run(
        [sys.executable, "-c", script, str(site)],
        cwd=tmp_path / "empty", capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    vehicle, count = done.stdout.split()
    assert vehicle == "uuv_casadi/examples/models/han2025_uuv.yaml"
    assert int(count) == len(list((ROOT / "configs" / "scenarios").glob("*.yaml")))
