"""A YAML file's text edited line by line, its comments kept: the pairs of block-style
mappings found by the composer's marks, lines replaced or inserted (`migrations`' rewrite).

An edit this cannot make without touching another pair's lines (a flow-style ``{...}``
mapping, a key that does not start its line) raises `NotLineBased`; the caller then writes
the mapping out whole instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml


class NotLineBased(Exception):
    """An edit the line-based rewrite cannot make."""


@dataclass(frozen=True)
class LineEdit:
    """Lines [start, end) of the file (0-based) replaced by `lines` (start == end: the
    lines are inserted before line `start`)."""

    start: int
    end: int
    lines: tuple[str, ...]


def block_root(text: str) -> yaml.MappingNode:
    """The composed top-level mapping of `text` (already parsed strictly), block style."""
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    if not isinstance(root, yaml.MappingNode) or root.flow_style or not root.value:
        raise NotLineBased
    return root


def first_key_line(mapping: yaml.MappingNode) -> int:
    """The line of a mapping's first key: after a file's leading comments."""
    return mapping.value[0][0].start_mark.line


def block_mapping(root: yaml.MappingNode, keys: tuple[str, ...]) -> yaml.MappingNode:
    """The block-style mapping at `keys` below `root`."""
    node: Any = root
    for name in keys:
        if not isinstance(node, yaml.MappingNode) or node.flow_style:
            raise NotLineBased
        node = next((v for k, v in node.value if getattr(k, "value", None) == name), None)
    if not isinstance(node, yaml.MappingNode) or node.flow_style:
        raise NotLineBased
    return node


def has_key(mapping: yaml.MappingNode, name: str) -> bool:
    """Whether `mapping` has the plain key `name`."""
    return any(isinstance(k, yaml.ScalarNode) and k.value == name for k, _ in mapping.value)


def pair_span(mapping: yaml.MappingNode, name: str, lines: list[str]) -> tuple[int, int]:
    """Lines [start, end) of `name`'s pair in block mapping `mapping`, with the comment
    lines indented under it that follow (a comment continued below its value)."""
    for key, value in mapping.value:
        if not (isinstance(key, yaml.ScalarNode) and key.value == name):
            continue
        start, column = key.start_mark.line, key.start_mark.column
        if lines[start][:column].strip() or key.end_mark.line != start:
            raise NotLineBased
        line, col = value.end_mark.line, value.end_mark.column
        end = len(lines) if line >= len(lines) else line + bool(lines[line][:col].strip())
        while end < len(lines) and lines[end].lstrip().startswith("#"):
            if len(lines[end]) - len(lines[end].lstrip()) <= column:
                break
            end += 1
        return start, end
    raise NotLineBased


def apply_edits(lines: list[str], edits: list[LineEdit]) -> str:
    """`lines` with `edits` made (insertions at one line kept in their order); edits that
    overlap raise `NotLineBased`."""
    lines = list(lines)
    ordered = sorted(enumerate(edits), key=lambda item: (item[1].start, item[0]), reverse=True)
    last = len(lines) + 1
    for _, edit in ordered:
        if edit.end > last:
            raise NotLineBased
        lines[edit.start : edit.end] = edit.lines
        last = edit.start
    return "".join(lines)
