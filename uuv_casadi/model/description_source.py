"""Reading a Gazebo description for ``uuv-casadi model import``: a URDF as it is, or a
xacro expanded with the `xacro` package, its ``$(find PKG)`` resolved over folders the user
names (no ROS installation needed); and the thrust limit of uuv_simulator's
thruster-manager config, which the descriptions leave out. Every failure is one line
naming the file (`UserError`, `ConfigError`)."""

from __future__ import annotations

import contextlib
import io
import os
import sys
import types
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from uuv_casadi.config import parse_yaml, read_text_file
from uuv_casadi.errors import ConfigError, UserError


def thruster_manager_limit(path: str | Path) -> float:
    """``thruster_manager.max_thrust`` [N] of a uuv_simulator thruster-manager config
    (``<vehicle>_control/config/thruster_manager.yaml``): the limit its allocation
    uses, which the description's plugins leave out."""
    data = parse_yaml(read_text_file(path), str(path))
    block = data.get("thruster_manager")
    value = block.get("max_thrust") if isinstance(block, dict) else None
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not value > 0:
        raise ConfigError(
            str(path), "thruster_manager.max_thrust", "expected a positive number [N]"
        )
    return float(value)


def parse_arg(text: str) -> tuple[str, str]:
    """``name:=value`` (xacro's and roslaunch's syntax) as (name, value)."""
    name, sep, value = text.partition(":=")
    if not sep or not name:
        raise UserError(f"--arg: expected name:=value, got {text!r}")
    return name, value


def _package_finder(description: Path, roots: Sequence[Path]) -> Callable[[str], str]:
    """``$(find PKG)``: the folder PKG in (or up to three levels below) each of `roots`,
    then in ``ROS_PACKAGE_PATH``'s folders, then beside each folder above the
    description; a one-line `UserError` when none has it."""
    env = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    ancestors = list(description.resolve().parents)

    def find(pkg: str) -> str:
        for root in (*roots, *env):
            if root.name == pkg and root.is_dir():
                return str(root.resolve())
            for depth in range(4):
                for hit in sorted(root.glob("/".join(["*"] * depth + [pkg]))):
                    if hit.is_dir():
                        return str(hit.resolve())
        for folder in ancestors:
            if folder.name == pkg:
                return str(folder)
            if (folder / pkg).is_dir():
                return str(folder / pkg)
        searched = ", ".join(str(r) for r in roots) or "none given"
        raise UserError(
            f"{description}: $(find {pkg}): no folder {pkg} in --package-path ({searched}), "
            "ROS_PACKAGE_PATH or beside the description's folders; give --package-path DIR"
        )

    return find


@contextlib.contextmanager
def _find_packages(find: Callable[[str], str]) -> Iterator[None]:
    """xacro resolves ``$(find PKG)`` with ``ament_index_python``; while expanding, that
    module is one whose `get_package_share_directory` is `find` (restored after)."""
    names = ("ament_index_python", "ament_index_python.packages")
    saved = {n: sys.modules.get(n) for n in names}
    top, packages = types.ModuleType(names[0]), types.ModuleType(names[1])
    packages.get_package_share_directory = find  # type: ignore[attr-defined]
    top.packages = packages  # type: ignore[attr-defined]
    sys.modules.update(dict(zip(names, (top, packages), strict=True)))
    try:
        yield
    finally:
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module


def expand(
    path: str | Path, args: Sequence[tuple[str, str]] = (), package_paths: Sequence[Path] = ()
) -> str:
    """The URDF text of `path`: the file itself, or its xacro expansion (with the xacro
    arguments `args`, ``$(find PKG)`` over `package_paths` first); a one-line `UserError`
    naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file (expected a URDF or xacro description)")
    try:
        raw = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read it ({exc})") from None
    if path.suffix != ".xacro" and "xmlns:xacro" not in raw:
        return raw
    try:
        import xacro
    except ImportError:
        raise UserError(
            f"{path}: a xacro file needs the xacro package: pip install 'uuv-casadi[import]'"
        ) from None
    find = _package_finder(path, package_paths)
    noise = io.StringIO()  # xacro's warnings (a redefined symbol) on stderr: not ours
    try:
        with _find_packages(find), contextlib.redirect_stderr(noise):
            doc = xacro.process_file(str(path.resolve()), mappings=dict(args))
    except UserError:
        raise
    except Exception as exc:  # xacro raises its own, expat's and eval's errors
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise UserError(f"{path}: xacro could not expand it: {reason}") from None
    return doc.toxml()


def parse_robot(text: str, source: str) -> ET.Element:
    """The ``<robot>`` element of a URDF's text (`UserError` naming `source` if the XML is
    malformed or its root is not a robot)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UserError(f"{source}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise UserError(f"{source}: expected a URDF (root element <robot>), got <{root.tag}>")
    return root
