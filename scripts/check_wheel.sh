#!/usr/bin/env bash
# The package as a user installs it. Builds the sdist and, from the sdist, the wheel
# (`python -m build`). Installs the wheel into a fresh virtual environment (its
# dependencies come from PyPI; pip's cache is reused). Then, from an empty folder, runs what
# a user starts with: --version, `examples`, a 30 s run (qlpv_mpc and the SIL program),
# `codegen`, then the export's build and its example programs; and, from a second empty
# folder, the commands whose default is a shipped file: `bench` (5 steps, casadi),
# `steptest` and `suite` (seed 0) with no CONFIG. The sdist must carry docs/.
#   scripts/check_wheel.sh      exit 0 if everything passed (CI: .ci/run)
# Nothing is left behind: the build cache (UUV_CASADI_BUILD_DIR, cold at the start), the
# cache-signing key (XDG_CONFIG_HOME) and matplotlib's cache all live in one temporary
# folder, and that folder is removed at exit. PYTHON picks the interpreter (default python3).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
python=${PYTHON:-python3}
work=$(mktemp -d "${TMPDIR:-/tmp}/uuv-check-wheel.XXXXXX")
trap 'rm -rf "$work"' EXIT
pip_flags=(--quiet --disable-pip-version-check)

step() { printf '[check_wheel %3d s] %s\n' "$SECONDS" "$*"; }
fail() {
    echo "check_wheel: $*" >&2
    exit 1
}
# quietly CMD...: CMD's output only if it fails.
quietly() {
    "$@" >"$work/quietly.log" 2>&1 || {
        tail -40 "$work/quietly.log"
        fail "$*: failed"
    }
}
# expect_exit CODE CMD...: CMD must exit with CODE.
expect_exit() {
    local want=$1 rc=0
    shift
    "$@" || rc=$?
    [ "$rc" = "$want" ] || fail "$*: exit $rc, expected $want"
}

step "sdist, then the wheel from it (python -m build)"
"$python" -m venv "$work/tools"
quietly "$work/tools/bin/pip" install "${pip_flags[@]}" build
# (the sdist step refreshes the checkout's uuv_casadi.egg-info/, as `pip install -e` does)
quietly "$work/tools/bin/python" -m build --outdir "$work/dist" "$repo"
sdist=$(echo "$work"/dist/uuv_casadi-*.tar.gz)
wheel=$(echo "$work"/dist/uuv_casadi-*-py3-none-any.whl)
[ -f "$sdist" ] && [ -f "$wheel" ] || fail "no sdist or wheel in $work/dist"
tar -tzf "$sdist" >"$work/sdist.txt"
for data in codegen/templates/controller/uuv_sil.c configs/scenarios/abeam.yaml \
    models/han2025_uuv.yaml; do
    grep -q "/$data\$" "$work/sdist.txt" || fail "the sdist lacks $data"
done
for page in "$repo"/docs/*.md; do
    grep -q "/docs/${page##*/}\$" "$work/sdist.txt" || fail "the sdist lacks docs/${page##*/}"
done

step "install the wheel into a fresh virtual environment"
"$python" -m venv "$work/venv"
quietly "$work/venv/bin/pip" install "${pip_flags[@]}" "$wheel"
cli=$work/venv/bin/uuv-casadi
export UUV_CASADI_BUILD_DIR=$work/cache XDG_CONFIG_HOME=$work/config MPLCONFIGDIR=$work/mpl
mkdir "$work/user"
cd "$work/user"

step "uuv-casadi --version, examples; the data the package finds is the checkout's"
version=$(sed -n 's/^__version__ = "\(.*\)"$/\1/p' "$repo/uuv_casadi/__init__.py")
[ "$("$cli" --version)" = "uuv-casadi $version" ] || fail "--version: $("$cli" --version)"
"$cli" examples ex
for folder in configs models; do
    diff -r -x __init__.py -x __pycache__ "$repo/$folder" "ex/$folder" ||
        fail "examples: ex/$folder differs from the checkout's"
done
expect_exit 2 "$cli" examples ex 2>err.txt
grep -q "exists; pass --force to overwrite it" err.txt && [ "$(wc -l <err.txt)" = 1 ] ||
    fail "examples into a full folder: $(cat err.txt)"
"$cli" examples ex --force >/dev/null
templates=$("$work/venv/bin/python" -c \
    'from uuv_casadi.codegen.generate import templates_dir; print(templates_dir())')
case $templates in "$work/venv/"*) ;; *) fail "templates found outside the venv: $templates" ;; esac
diff -r -x __init__.py -x __pycache__ "$repo/codegen/templates" "$templates" ||
    fail "the installed templates differ from the checkout's"

step "two lanes at once: runs (qlpv_mpc, sil) | codegen, make and the examples, the defaults"
printf 'base: ex/configs/paper_docking.yaml\nsimulation:\n  duration_s: 30\n' >short.yaml
runs() {
    local start=$SECONDS
    # 30 simulated seconds cannot dock: exit 3 (mission failed) with the run's files written
    expect_exit 3 "$cli" run short.yaml --out run-mpc --quiet
    expect_exit 3 "$cli" run short.yaml --controller sil --out run-sil --quiet
    [ -s run-mpc/metrics.json ] && [ -s run-sil/metrics.json ] || fail "runs: no metrics.json"
    echo "lane runs: $((SECONDS - start)) s"
}
# The defaults, from an empty folder: the shipped configs (and the models they name) in place.
defaults() {
    local start=$SECONDS
    mkdir "$work/empty" && cd "$work/empty"
    "$cli" bench --backend casadi --steps 5
    "$cli" steptest
    [ -s runs/step_test/step_test.json ] || fail "steptest: no runs/step_test/step_test.json"
    "$cli" suite --seeds 0 2>suite.err || fail "suite: exit $? ($(tail -1 suite.err))"
    grep -q "^suite: no configs/scenarios/ here; flying the shipped suite" suite.err ||
        fail "suite: no line on the shipped suite"
    local flights scenarios
    flights=$(($(wc -l <runs/suite/suite.csv) - 1))
    scenarios=$(find "$repo/configs/scenarios" -name "*.yaml" | wc -l)
    [ "$flights" = "$scenarios" ] || fail "suite: $flights flights for $scenarios scenarios"
    [ "$(ls -A "$work/empty")" = "runs"$'\n'"suite.err" ] || fail "defaults: wrote $(ls -A)"
    echo "lane defaults: $((SECONDS - start)) s"
}
export_build() {
    local start=$SECONDS
    "$cli" codegen ex/configs/paper_docking.yaml --out export --no-measure
    make -C export/long
    make -C export/short
    for phase in long short; do
        "export/$phase/uuv_${phase}_step_example" "export/$phase/example_input.txt" 10 |
            tee "export/$phase/example.log"
        grep -q "^failed: 0 of 200 calls" "export/$phase/example.log" ||
            fail "the $phase example failed"
    done
    echo "lane export: $((SECONDS - start)) s"
}
export_and_defaults() {
    export_build
    defaults
}
runs >"$work/runs.log" 2>&1 & # a subshell: set -e holds, and `fail` ends the lane only
runs_pid=$!
export_and_defaults >"$work/export.log" 2>&1 &
export_pid=$!
status=0
wait "$runs_pid" || { status=1 && tail -40 "$work/runs.log"; }
wait "$export_pid" || { status=1 && tail -40 "$work/export.log"; }
[ "$status" = 0 ] || fail "a lane failed (its log's tail above)"
grep -h "not docked\|^lane " "$work/runs.log" "$work/export.log"
step "passed"
