"""Fuzz the configuration loaders: every mutated shipped file loads or is rejected cleanly.

Reproducible (`derandomize`, no example database) and load only: about 900 random cases
in three families driving `tests/config_fuzz.py` -- byte-level mutations of the shipped
YAML, structure-level ones (a key path's value replaced, a key deleted or added), and
hypothesis strategies over the config schema (a value of the type the loader checks at a
key path, of any size). Then one regression test per fixed hostile input
(`config_fuzz.special_cases`; the few found at run time also fly 20 s) and the command
line's exit code for a rejected file. Long campaigns with short simulations of everything
that loads: ``python scripts/fuzz_configs.py --cases 5000``."""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
import subprocess
import sys
import typing
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests import config_fuzz as cf
from uuv_casadi.model.derived import summary
from uuv_casadi.model.vehicle import load_vehicle

TARGET_NAMES = sorted(cf.TARGETS)
FUZZ = {
    "deadline": None,
    "derandomize": True,  # the same examples on every run: CI is reproducible
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
#: A seed has nothing to shrink (another seed is another case): report the first failure.
NO_SHRINK = {**FUZZ, "phases": [Phase.explicit, Phase.generate]}


@pytest.fixture(autouse=True, scope="module")
def _memory_cap():
    """The workers' 6 GiB address-space cap, here too: a runaway load is a MemoryError
    (a crash of the case), not the CI machine out of memory."""
    with cf.memory_limit():
        yield


def _assert_clean(case: cf.Case) -> cf.Outcome:
    """Load `case`; fail with the case and its outcome unless accepted or cleanly rejected."""
    outcome = cf.classify(case, run_seconds=None)
    assert outcome.ok, cf.describe(case, outcome)
    return outcome


@settings(max_examples=350, **NO_SHRINK)
@given(
    target=st.sampled_from(TARGET_NAMES),
    mutator=st.sampled_from(cf.BYTE_MUTATORS),
    seed=st.integers(0, 2**32 - 1),
)
def test_byte_mutations_load_or_reject_cleanly(target: str, mutator: str, seed: int) -> None:
    _assert_clean(cf.random_case(target, mutator, seed))


@settings(max_examples=300, **NO_SHRINK)
@given(
    target=st.sampled_from(TARGET_NAMES),
    mutator=st.sampled_from(cf.STRUCTURE_MUTATORS),
    seed=st.integers(0, 2**32 - 1),
)
def test_structure_mutations_load_or_reject_cleanly(target: str, mutator: str, seed: int) -> None:
    _assert_clean(cf.random_case(target, mutator, seed))


# -- hypothesis strategies over the config schema ------------------------------------------

_HOSTILE = st.sampled_from(
    [math.nan, math.inf, -math.inf, 0, -1, 1e300, -1e300, 1e-320, 10**400, -(10**20), "",
     "x" * 5000, True, None, [], {}, cf.nested_list(200), {1: "a", "zz": "b"}]
)  # fmt: skip
_NUMBERS = st.one_of(
    st.floats(),  # nan, inf, subnormals, huge
    st.integers(),
    st.integers(10**300, 10**400),  # beyond a float
)
_OPERATORS = st.sampled_from(["+", "-", "*", "/", "**", "%"])
_FUNCTIONS = st.sampled_from(["sin", "exp", "sqrt", "tan", "abs", "log"])
_EXPRESSIONS = st.recursive(
    st.sampled_from(["t", "pi", "0", "1", "0.5", "1e308", "1e-320", "1e400", "1j", "x"]),
    lambda inner: st.one_of(
        st.builds("({}{}{})".format, inner, _OPERATORS, inner),
        st.builds("{}({})".format, _FUNCTIONS, inner),
        st.builds("-{}".format, inner),
    ),
    max_leaves=12,
)


def schema_values(tp: Any, key: Any) -> st.SearchStrategy[Any]:
    """Values for a key whose loader type is `tp`: mostly of that YAML type (any size, so the
    range checks decide), sometimes anything hostile."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is float:
        typed: st.SearchStrategy[Any] = _NUMBERS
    elif tp is int:
        typed = st.one_of(st.integers(), st.sampled_from([2**63, 2**63 + 1, -(2**63)]))
    elif tp is bool:
        typed = st.one_of(st.booleans(), st.sampled_from([0, 1, "yes", "true"]))
    elif tp is str:
        typed = _EXPRESSIONS if key in ("x", "y", "z", "psi") else st.text(max_size=60)
    elif isinstance(tp, type) and issubclass(tp, enum.Enum):
        typed = st.one_of(st.sampled_from([m.value for m in tp]), st.text(max_size=10))
    elif origin is typing.Literal:
        typed = st.one_of(st.sampled_from(args), st.text(max_size=10))
    elif origin is tuple and args and args[-1] is not Ellipsis:
        exact = st.tuples(*(schema_values(a, None) for a in args)).map(list)
        typed = st.one_of(exact, st.lists(_NUMBERS, max_size=6))
    elif origin is tuple and args:
        typed = st.lists(schema_values(args[0], None), max_size=8)
    else:  # a section (dataclass) or a mapping: whatever comes
        typed = st.dictionaries(st.one_of(st.text(max_size=8), st.integers()), _HOSTILE, max_size=3)
    return st.one_of(typed, typed, typed, _HOSTILE)


@settings(max_examples=250, **FUZZ)
@given(data=st.data(), target=st.sampled_from(TARGET_NAMES))
def test_schema_typed_values_load_or_reject_cleanly(data: st.DataObject, target: str) -> None:
    base = yaml.safe_load(cf.base_text(target))
    path = data.draw(st.sampled_from(list(cf.key_paths(base))), label="path")
    tp = cf.schema_type(target, base, path)
    value = data.draw(schema_values(tp, path[-1]), label="value")
    _assert_clean(cf.value_case(target, path, value))


# -- the fixed hostile inputs --------------------------------------------------------------

#: Loads for minutes with the prescribed-motion check over 86.4 million grid points, out of
#: reach of SIGALRM (inside CasADi): checked in a subprocess killed after a time limit.
SUBPROCESS_SPECIALS = {"special:fine_grid_day"}


def _special_param(case: cf.Case) -> Any:
    marks = []
    if case.special_vehicle == "fifo" and not hasattr(os, "mkfifo"):
        marks.append(pytest.mark.skip(reason="os.mkfifo is not available on this platform"))
    return pytest.param(case, id=case.case_id.removeprefix("special:"), marks=marks)


#: The regression tests' limits: a fixed case loads in well under a second, and the cases
#: found at run time ("runs") fly this long.
SPECIAL_TIMEOUT_S = 10.0
SPECIAL_RUN_SECONDS = 20.0


@pytest.mark.parametrize(
    "case",
    [_special_param(c) for c in cf.special_cases() if c.case_id not in SUBPROCESS_SPECIALS],
)
def test_special_case(case: cf.Case) -> None:
    run = SPECIAL_RUN_SECONDS if case.expect == "runs" else None
    timeout = cf.RUN_TIMEOUT_S if run else SPECIAL_TIMEOUT_S
    outcome = cf.classify(case, run_seconds=run, timeout_s=timeout)
    assert outcome.ok, cf.describe(case, outcome)
    if case.expect in ("accepted", "rejected"):
        assert outcome.kind == case.expect, cf.describe(case, outcome)


@pytest.mark.parametrize("case_id", sorted(SUBPROCESS_SPECIALS))
def test_special_case_in_subprocess(case_id: str) -> None:
    """A case whose load may not return to Python for minutes: a worker process with the
    memory cap, killed after `LOAD_TIMEOUT_S` (a hang)."""
    code = (
        "import dataclasses, json, sys; from tests import config_fuzz as cf; cf.limit_memory(); "
        f"o = cf.classify(cf.case_from_id({case_id!r}), None); "
        "print(json.dumps(dataclasses.asdict(o)))"
    )
    root = Path(cf.ROOT)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=cf.LOAD_TIMEOUT_S + 15,
            check=False,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case_id}: hang (no result within {cf.LOAD_TIMEOUT_S + 15:g} s)")
    assert proc.returncode == 0, proc.stderr[-2000:]
    outcome = cf.Outcome(**json.loads(proc.stdout.strip().splitlines()[-1]))
    assert outcome.ok, f"{case_id}: {outcome}"


def test_heavy_vehicle_loads_and_summarises(tmp_path: Path) -> None:
    """net_buoyancy_N = -1000 is a plausible (negatively buoyant) vehicle: it loads, and the
    `model show` summary is computed without a failure."""
    case = cf.case_from_id("special:net_buoyancy_-1000")
    path = tmp_path / "heavy.yaml"
    path.write_bytes(case.content)
    info = summary(load_vehicle(path))
    assert info["buoyancy_N"] < info["weight_N"]
    assert info["free_ascent_speed_m_s"] < 0  # it sinks


@pytest.mark.parametrize("case_id", ["special:seed_-1", "special:alias_bomb"])
def test_cli_rejects_with_one_line_and_exit_2(tmp_path: Path, case_id: str) -> None:
    """``uuv-casadi run`` on a rejected file: ``uuv-casadi: error: <one line>``, exit 2."""
    case = cf.case_from_id(case_id)
    steps = cf.materialize(case, tmp_path)
    assert steps
    scenario = tmp_path / cf.TARGETS[case.target].path.name
    if cf.TARGETS[case.target].kind is not cf.Kind.SCENARIO:
        scenario = tmp_path / "carrier_scenario.yaml"
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "run", str(scenario), "--quiet", "--out",
         str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120, check=False, cwd=cf.ROOT,
    )  # fmt: skip
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("uuv-casadi: error: "), proc.stderr
    assert cf.message_problem(lines[0].removeprefix("uuv-casadi: error: ")) is None


def test_engine_reproduces_cases_from_their_ids() -> None:
    """A case id is all a report needs: the same id gives the same bytes."""
    ids = cf.case_ids(len(cf.special_cases()) + 20, seed=7)
    assert ids == cf.case_ids(len(ids), seed=7)
    for case_id in ids[-20:]:
        assert cf.case_from_id(case_id) == cf.case_from_id(case_id)
    assert {c.mutator for c in map(cf.case_from_id, cf.case_ids(400, 1))} >= set(cf.MUTATORS)


def test_message_rules() -> None:
    assert cf.message_problem("f.yaml: a.b: expected a number, got 'x'") is None
    assert cf.message_problem("two\nlines")
    assert cf.message_problem("x" * (cf.MAX_MESSAGE_CHARS + 1))
    assert cf.message_problem("bell \x07")
    assert cf.message_problem("")
    assert dataclasses.is_dataclass(cf.Outcome)
