"""What a reviewer opens: summary.html (one self-contained file) and trials.parquet.

summary.html holds the success-rate table beside the paper's sea trials, the successes per
current condition, and the campaign's figures embedded as PNG data, so it can be mailed or
attached to a review without the folder; a robustness sweep's summary.html holds its table,
its figure and each level's campaign figures side by side (`robustness_html`).
trials.parquet is trials.csv as typed columns
(written when pyarrow is installed; trials.csv stays the record of the campaign).
"""

from __future__ import annotations

import base64
import html
import importlib.util
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uuv_casadi.campaign.summary import CONDITION_NOTE, Table, summary_tables
from uuv_casadi.plots.style import significant

SUMMARY_HTML = "summary.html"
TRIALS_CSV = "trials.csv"
TRIALS_PARQUET = "trials.parquet"
_STYLE = (
    "body{font-family:sans-serif;margin:2em;max-width:75em}"
    "table{border-collapse:collapse;margin:1em 0}"
    "td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}"
    "td:first-child,th:first-child{text-align:left}"
    "img{max-width:100%;display:block;margin:1em 0}"
)


#: Each campaign figure's heading and caption (a figure not named here: its file name).
FIGURES = {
    "campaign_polar": (
        "Success and accuracy against the current",
        "Per controller, each current condition (compass direction the current flows "
        "towards, north up; radius its speed [kn]): top, the share of trials that docked; "
        "bottom, the docked trials' median horizontal terminal error [m] (x: none docked). "
        "Marker size: the number of trials of the condition.",
    ),
    "terminal_error_hist": (
        "Terminal errors of the docked trials",
        "Histograms of the docked trials' terminal error in x, y [m] and heading [deg]; "
        "the legend gives each controller's number of docked trials.",
    ),
    "failed_trajectories": (
        "Failed trials: the rod tip relative to the fork",
        "Each failed trial's rod tip from the fork mouth: left from above (the cross: "
        "the fork), right its height above the fork [m] against time.",
    ),
    "robustness": (
        "Success rate against the model error",
        "Docked share with its Wilson 95 % interval, and the docked trials' median "
        "terminal |xy| error [m], against the model-error level e.",
    ),
}

#: A decimal with more digits than a measurement carries ("431.1500000000294").
_LONG_DECIMAL = re.compile(r"-?\d+\.\d{5,}(?:e[-+]?\d+)?")


def rounded(cell: str) -> str:
    """`cell` with every long decimal in it at 4 significant digits (`style.significant`)."""
    return _LONG_DECIMAL.sub(lambda m: significant(float(m.group()), 4), cell)


def _table(table: Table) -> str:
    header, rows = table
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(rounded(c))}</td>" for c in cells) + "</tr>"
        for cells in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def summary_html(summary: dict[str, Any], figures: Sequence[Path]) -> str:
    """The campaign on one page: its tables and `figures` (PNG files) inlined."""
    main, by_condition = summary_tables(summary)
    meta = summary.get("campaign", {})
    title = f"Campaign: {Path(str(meta.get('config', 'campaign'))).name}"
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{_STYLE}</style></head><body><h1>{html.escape(title)}</h1>",
        f"<p>seed {html.escape(str(meta.get('seed', '-')))}, "
        f"{html.escape(str(meta.get('trials', '-')))} trials per controller</p>",
        "<h2>Success rate</h2>",
        _table(main),
    ]
    if by_condition is not None:
        parts += [f"<h2>Per current condition</h2><p>{html.escape(CONDITION_NOTE)}</p>"]
        parts.append(_table(by_condition))
    for figure in figures:
        heading, caption = FIGURES.get(figure.stem, (figure.stem.replace("_", " "), ""))
        parts.append(f"<h2>{html.escape(heading)}</h2>")
        parts.append(f"<figure>{_image(figure)}<figcaption>{html.escape(caption)} "
                     f"({html.escape(figure.name)})</figcaption></figure>")  # fmt: skip
    parts.append(
        f"<p>Every trial, one row each: <a href='{TRIALS_CSV}'>{TRIALS_CSV}</a> "
        "(beside this file).</p>"
    )
    parts.append("</body></html>\n")
    return "\n".join(parts)


def _image(figure: Path) -> str:
    data = base64.b64encode(figure.read_bytes()).decode("ascii")
    return f"<img alt='{html.escape(figure.name)}' src='data:image/png;base64,{data}'>"


def robustness_html(
    title: str,
    table: Table,
    note: str,
    figures: Sequence[Path],
    per_level: dict[str, Sequence[Path]],
) -> str:
    """A robustness sweep on one page: its table, its figures and, side by side in one
    table, each level's campaign figures (nominal first), by figure name."""
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{_STYLE}</style></head><body><h1>{html.escape(title)}</h1>",
        "<h2>Success rate against the model error</h2>",
        _table(table),
        f"<p>{html.escape(note)}</p>",
        *(_image(f) for f in figures),
    ]
    names = sorted({f.name for paths in per_level.values() for f in paths})
    if names:
        parts.append("<h2>Each level's campaign figures</h2><table><thead><tr><th></th>")
        parts += [f"<th>{html.escape(level)}</th>" for level in per_level]
        parts.append("</tr></thead><tbody>")
        for name in names:
            parts.append(f"<tr><td>{html.escape(Path(name).stem.replace('_', ' '))}</td>")
            for paths in per_level.values():
                found = [f for f in paths if f.name == name]
                parts.append(f"<td>{_image(found[0]) if found else '-'}</td>")
            parts.append("</tr>")
        parts.append("</tbody></table>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def parquet_available() -> bool:
    return importlib.util.find_spec("pyarrow") is not None


def write_parquet(rows: Sequence[dict[str, Any]], columns: Sequence[str], path: Path) -> bool:
    """trials.parquet from the typed rows of trials.csv; False (nothing written) without
    pyarrow. A column whose values mix numbers and text is written as text."""
    if not parquet_available():
        return False
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    for name in columns:
        values = [r.get(name) for r in rows]
        try:
            arrays[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[name] = pa.array([None if v is None else str(v) for v in values])
    pq.write_table(pa.table(arrays), path)
    return True
