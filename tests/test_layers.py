"""The package's one-way layer order, and no import cycles, read from the source with `ast`."""

from __future__ import annotations

import ast
from collections.abc import Mapping, Sequence
from pathlib import Path

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "ground",
        (
            "uuv_casadi",
            "uuv_casadi.errors",
            "uuv_casadi.config",
            "uuv_casadi.frames",
            "uuv_casadi.buffered",
            "uuv_casadi.memo",
            "uuv_casadi.safe_files",
            "uuv_casadi.progress",
            "uuv_casadi.yaml_lines",
            "uuv_casadi.migrations",
            "uuv_casadi.rewrite",
        ),
    ),
    ("model", ("uuv_casadi.model",)),
    ("scheduling", ("uuv_casadi.scheduling",)),
    ("discretisation", ("uuv_casadi.discretisation",)),
    ("formulation", ("uuv_casadi.formulation",)),
    ("codegen", ("uuv_casadi.codegen",)),
    ("controller", ("uuv_casadi.controller",)),
    ("guidance", ("uuv_casadi.guidance",)),
    ("mission", ("uuv_casadi.mission",)),
    ("scenario", ("uuv_casadi.scenario", "uuv_casadi.examples")),
    ("simulation", ("uuv_casadi.simulation",)),
    ("metrics", ("uuv_casadi.metrics",)),
    ("plots", ("uuv_casadi.plots",)),
    ("fieldlog", ("uuv_casadi.fieldlog",)),
    ("identification", ("uuv_casadi.identification",)),
    ("reporting", ("uuv_casadi.reporting",)),
    ("bench", ("uuv_casadi.bench",)),
    ("campaign", ("uuv_casadi.campaign",)),
    ("cli", ("uuv_casadi.cli",)),
)
"""Layers, lowest first: (name, dotted module prefixes). docs/architecture.md's table is its spec.

A module may import from its own layer or a lower one, never a higher one. A module belongs to
the layer of its longest matching prefix; a bare package name (no dot) matches only the package's
`__init__`, so a new top-level module matches no layer and fails until it is added here.
"""

Layers = Sequence[tuple[str, Sequence[str]]]
ImportGraph = Mapping[str, set[str]]

PACKAGE_DIR = Path(__file__).resolve().parents[1] / "uuv_casadi"


def module_names(package_dir: Path) -> dict[str, Path]:
    """Dotted name -> source file for every module under `package_dir` (packages as `__init__`)."""
    names: dict[str, Path] = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = path.relative_to(package_dir.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _imported(
    node: ast.Import | ast.ImportFrom, module: str, is_package: bool, known: set[str]
) -> set[str]:
    """Modules one import names; `from m import y` is `m.y` if that module exists, else `m`."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names}
    if node.level:
        package = module.split(".") if is_package else module.split(".")[:-1]
        base = package[: len(package) - node.level + 1]
        source = ".".join([*base, node.module] if node.module else base)
    else:
        source = node.module or ""
    targets = set()
    for alias in node.names:
        submodule = f"{source}.{alias.name}"
        targets.add(submodule if submodule in known else source)
    return targets


def collect_imports(package_dir: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, lazy (in-function) imports included."""
    package = package_dir.name
    files = module_names(package_dir)
    known = set(files)
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                targets |= _imported(node, module, is_package, known)
        graph[module] = {t for t in targets if t == package or t.startswith(package + ".")}
    return graph


def layer_of(module: str, layers: Layers) -> int | None:
    """Index of the layer whose prefix is the longest match for `module`, or None."""
    best: tuple[int, int] | None = None  # (prefix length, layer index)
    for index, (_, prefixes) in enumerate(layers):
        for prefix in prefixes:
            nested = "." in prefix and module.startswith(prefix + ".")
            if (module == prefix or nested) and (best is None or len(prefix) > best[0]):
                best = (len(prefix), index)
    return None if best is None else best[1]


def layer_violations(imports: ImportGraph, layers: Layers) -> list[str]:
    """Upward imports as `importer (layer) -> imported (layer)`, and modules in no layer."""
    problems: list[str] = []
    modules = set(imports).union(*imports.values())
    for module in sorted(m for m in modules if layer_of(m, layers) is None):
        problems.append(f"{module} matches no layer: add it to a layer")
    for importer in sorted(imports):
        low = layer_of(importer, layers)
        for imported in sorted(imports[importer]):
            high = layer_of(imported, layers)
            if low is not None and high is not None and high > low:
                problems.append(f"{importer} ({layers[low][0]}) -> {imported} ({layers[high][0]})")
    return problems


def find_cycle(imports: ImportGraph) -> list[str]:
    """One import cycle as `[a, b, ..., a]` (a self-import is `[a, a]`), or [] if there is none."""
    done: set[str] = set()
    stack: list[str] = []
    on_stack: set[str] = set()

    def visit(module: str) -> list[str]:
        stack.append(module)
        on_stack.add(module)
        for imported in sorted(imports.get(module, ())):
            if imported in on_stack:
                return [*stack[stack.index(imported) :], imported]
            if imported not in done:
                cycle = visit(imported)
                if cycle:
                    return cycle
        stack.pop()
        on_stack.discard(module)
        done.add(module)
        return []

    for module in sorted(imports):
        if module not in done:
            cycle = visit(module)
            if cycle:
                return cycle
    return []


def test_imports_follow_the_layer_order() -> None:
    """No module imports from a higher layer, and every module is in a layer."""
    problems = layer_violations(collect_imports(PACKAGE_DIR), LAYERS)
    assert not problems, "imports against the layer order:\n" + "\n".join(problems)


def test_no_import_cycles() -> None:
    """The module import graph, lazy imports included, is acyclic."""
    cycle = find_cycle(collect_imports(PACKAGE_DIR))
    assert not cycle, "import cycle:\n" + " -> ".join(cycle)


def test_checker_reports_upward_imports_and_cycles(tmp_path: Path) -> None:
    """A synthetic package with an upward, a relative, a lazy and a cyclic import is caught."""
    files = {
        "__init__.py": "",
        "low.py": "def f():\n    from pkg.high import g\n",
        "high/__init__.py": "from . import sub\n",
        "high/sub.py": "from pkg import high\nfrom ..low import f\n",
        "stray.py": "import pkg.low\n",
    }
    for name, text in files.items():
        (tmp_path / "pkg" / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "pkg" / name).write_text(text)
    layers = (("ground", ("pkg",)), ("low", ("pkg.low",)), ("high", ("pkg.high",)))

    imports = collect_imports(tmp_path / "pkg")

    assert imports == {
        "pkg": set(),
        "pkg.low": {"pkg.high"},
        "pkg.high": {"pkg.high.sub"},
        "pkg.high.sub": {"pkg.high", "pkg.low"},
        "pkg.stray": {"pkg.low"},
    }
    assert layer_violations(imports, layers) == [
        "pkg.stray matches no layer: add it to a layer",
        "pkg.low (low) -> pkg.high (high)",
    ]
    assert find_cycle(imports) == ["pkg.high", "pkg.high.sub", "pkg.high"]
    assert find_cycle({"a": {"a"}}) == ["a", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) == []


def _documented_layers() -> list[str]:
    """The layer column of docs/architecture.md's layer table, in order (continuation rows
    skipped)."""
    page = (PACKAGE_DIR.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = page.split("\n## Layers\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    cells = [row.split("|")[1].strip() for row in rows[1:]]  # skip the header
    return [cell for cell in cells if cell and not cell.startswith("---")]


def test_documented_layer_table_is_the_layer_table():
    assert _documented_layers() == [name for name, _ in LAYERS]
