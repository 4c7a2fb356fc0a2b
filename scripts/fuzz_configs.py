"""Fuzz the configuration loaders at length, with short simulations of what loads.

    python scripts/fuzz_configs.py --cases 5000                  # 20 s runs, all cores
    python scripts/fuzz_configs.py --cases 200 --run-seconds 0   # load only
    python scripts/fuzz_configs.py --replay paper_docking/set_hostile/12345

Runs the special cases of ``tests/config_fuzz.py`` and then random ones (seeded, so a run
is reproducible) in worker processes: each has its own ``UUV_CASADI_BUILD_DIR``, a 6 GiB
address-space cap and a SIGALRM time limit per case; a worker that does not answer in time
(stuck in C code) is killed and replaced, and the case counts as a hang. Prints counts per
outcome, file and mutator, then every crash, hang and bad_message with its id and the
command that replays it; writes a JSON report. Exit status 1 if there was any of those.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import multiprocessing
import os
import re
import shutil
import signal
import sys
import tempfile
import time
import traceback
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests import config_fuzz as cf  # noqa: E402 -- needs the repository root on sys.path

#: Extra seconds a worker gets past its SIGALRM limit before the parent kills it.
KILL_GRACE_S = 30.0


@dataclasses.dataclass
class Worker:
    """A worker process, its end of the pipe and the case it is running (if any)."""

    process: multiprocessing.process.BaseProcess
    conn: Connection
    case_id: str | None = None
    started: float = 0.0


def worker_main(
    conn: Connection, index: int, run_seconds: float, timeout_s: float, log_dir: str
) -> None:
    """Classify the case ids the parent sends until it sends None. The worker's output
    (CasADi warnings, a C++ abort message) goes to log_dir/worker-<index>.log, its solver
    cache to log_dir/build-<index> (removed by the parent at the end)."""
    log = os.open(Path(log_dir) / f"worker-{index}.log", os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    os.dup2(log, 1)
    os.dup2(log, 2)
    build_dir = Path(log_dir) / f"build-{index}"
    build_dir.mkdir(exist_ok=True)
    os.environ["UUV_CASADI_BUILD_DIR"] = str(build_dir)
    cf.limit_memory()
    while True:
        case_id = conn.recv()
        if case_id is None:
            break
        try:
            case = cf.case_from_id(case_id)
            outcome = cf.classify(case, run_seconds or None, timeout_s)
            about = {"target": case.target, "mutator": case.mutator, "mutation": case.detail}
        except Exception as exc:  # the engine itself failed: report, keep serving
            outcome = cf.Outcome("crash", "engine", f"{type(exc).__name__}: {exc}")
            about = {}
        conn.send((about, dataclasses.asdict(outcome)))


def _start_worker(
    ctx: Any, index: int, run_seconds: float, timeout_s: float, log_dir: str
) -> Worker:
    parent_end, child_end = ctx.Pipe()
    process = ctx.Process(
        target=worker_main, args=(child_end, index, run_seconds, timeout_s, log_dir), daemon=True
    )
    process.start()
    child_end.close()
    return Worker(process, parent_end)


def _stop(worker: Worker) -> None:
    worker.process.kill()
    worker.process.join(5)
    worker.conn.close()


Result = tuple[dict[str, str], cf.Outcome]  # (target, mutator, mutation), outcome


def _about(case_id: str) -> dict[str, str]:
    """Target, mutator and mutation of a case (from its id alone if it cannot be rebuilt)."""
    try:
        case = cf.case_from_id(case_id)
    except Exception as exc:
        parts = case_id.split("/")
        target, mutator = (parts[0], parts[1]) if len(parts) == 3 else ("?", "special")
        return {"target": target, "mutator": mutator, "mutation": f"(engine failed: {exc!r})"}
    return {"target": case.target, "mutator": case.mutator, "mutation": case.detail}


def run_cases(
    ids: list[str], workers: int, run_seconds: float, timeout_s: float
) -> dict[str, Result]:
    """Classify every case id across `workers` processes (spawned: nothing shared)."""
    from tqdm import tqdm

    ctx = multiprocessing.get_context("spawn")
    log_dir = tempfile.mkdtemp(prefix="uuv-fuzz-logs-")
    print(f"worker output (CasADi warnings, aborts): {log_dir}/worker-*.log", file=sys.stderr)
    pool = [_start_worker(ctx, i, run_seconds, timeout_s, log_dir) for i in range(workers)]
    pending = collections.deque(ids)
    results: dict[str, Result] = {}
    spawned = workers
    bar = tqdm(total=len(ids), unit="case", smoothing=0.05)
    try:
        while len(results) < len(ids):
            for worker in pool:
                if worker.case_id is None and pending:
                    worker.case_id, worker.started = pending.popleft(), time.monotonic()
                    worker.conn.send(worker.case_id)
            busy = [w for w in pool if w.case_id is not None]
            wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=1.0)
            for i, worker in enumerate(pool):
                if worker.case_id is None:
                    continue
                answer = None
                if worker.conn.poll():
                    try:
                        answer = worker.conn.recv()
                    except (EOFError, OSError):
                        answer = None
                if answer is not None:
                    about, fields = answer
                    results[worker.case_id] = (
                        about or _about(worker.case_id),
                        cf.Outcome(**fields),
                    )
                    worker.case_id = None
                    bar.update(1)
                    continue
                elapsed = time.monotonic() - worker.started
                died = not worker.process.is_alive()
                if died or elapsed > timeout_s + KILL_GRACE_S:
                    if died:
                        code = worker.process.exitcode or 0
                        how = signal.Signals(-code).name if code < 0 else f"exit code {code}"
                        outcome = cf.Outcome("crash", "worker", f"worker died ({how})")
                    else:
                        outcome = cf.Outcome("hang", "worker", f"killed after {elapsed:.0f} s")
                    outcome = dataclasses.replace(outcome, seconds=round(elapsed, 3))
                    results[worker.case_id] = (_about(worker.case_id), outcome)
                    bar.update(1)
                    _stop(worker)
                    pool[i] = _start_worker(ctx, spawned, run_seconds, timeout_s, log_dir)
                    spawned += 1
    finally:
        bar.close()
        for worker in pool:
            try:
                worker.conn.send(None)
            except OSError:
                pass
        for worker in pool:
            worker.process.join(5)
            if worker.process.is_alive():
                _stop(worker)
        for build_dir in Path(log_dir).glob("build-*"):
            shutil.rmtree(build_dir, ignore_errors=True)
    return results


def _table(title: str, rows: dict[str, collections.Counter[str]], kinds: list[str]) -> str:
    width = max([len(title), *map(len, rows)])
    head = f"{title:<{width}} | " + " | ".join(f"{k:>11}" for k in kinds) + " |   total"
    lines = [head, "-" * len(head)]
    for name in sorted(rows):
        counts = rows[name]
        cells = " | ".join(f"{counts.get(k, 0):>11}" for k in kinds)
        lines.append(f"{name:<{width}} | {cells} | {sum(counts.values()):>7}")
    return "\n".join(lines)


def defect_class(outcome: cf.Outcome) -> str:
    """Group similar defects: the kind, the package frame and the message without its
    numbers, quoted values and temporary paths."""
    text = re.sub(r"/tmp/[^\s:'\"]+", "<tmp>", outcome.detail)
    text = re.sub(r"#x[0-9a-fA-F]+", "#x…", text)
    text = re.sub(r"'[^']*'|\"[^\"]*\"", "'…'", text)
    text = re.sub(r"[-+]?\d[\d.e+-]*", "#", text)
    return f"{outcome.kind} [{outcome.stage}] {outcome.where or '-'}: {text[:120]}"


def report(ids: list[str], results: dict[str, Result], elapsed: float) -> dict[str, Any]:
    """Print the summary tables and every defect; return the JSON report."""
    kinds = ["accepted", "rejected", *cf.DEFECTS]
    per_outcome = collections.Counter(results[i][1].kind for i in ids)
    per_file: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    per_mutator: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    cases = []
    for case_id in ids:
        about, outcome = results[case_id]
        per_file[about["target"]][outcome.kind] += 1
        per_mutator[about["mutator"]][outcome.kind] += 1
        cases.append({"id": case_id, **about, **dataclasses.asdict(outcome)})
    print(f"\n{len(ids)} cases in {elapsed:.0f} s")
    print(" ".join(f"{k}: {per_outcome.get(k, 0)}" for k in kinds))
    print()
    print(_table("file", per_file, kinds))
    print()
    print(_table("mutator", per_mutator, kinds))
    defects = [c for c in cases if c["kind"] in cf.DEFECTS]
    classes: dict[str, list[str]] = collections.defaultdict(list)
    for c in defects:
        classes[defect_class(results[c["id"]][1])].append(c["id"])
    if classes:
        print(f"\n{len(classes)} defect classes:")
        for name, members in sorted(classes.items(), key=lambda kv: -len(kv[1])):
            print(f"  {len(members):5d} x {name}\n          e.g. {members[0]}")
        print(f"\n{len(defects)} defects (replay: python scripts/fuzz_configs.py --replay ID):")
        for c in defects:
            print(f"  {c['kind']:<11} {c['id']}\n      mutation: {c['mutation']}")
            print(
                f"      {c['stage']}: {c['detail']}" + (f"  @ {c['where']}" if c["where"] else "")
            )
    return {
        "elapsed_s": round(elapsed, 1),
        "counts": dict(per_outcome),
        "per_file": {k: dict(v) for k, v in per_file.items()},
        "per_mutator": {k: dict(v) for k, v in per_mutator.items()},
        "defect_classes": {k: v for k, v in classes.items()},
        "cases": cases,
    }


def replay(case_id: str, run_seconds: float) -> int:
    """Rerun one case in this process with a full traceback; exit 0 if it was fine."""
    import uuv_casadi.simulation.mission_loop as mission_loop

    original = mission_loop.one_line

    def one_line_with_traceback(text: object, *args: Any) -> str:
        if sys.exc_info()[0] is not None:  # the mission loop caught a mid-run exception
            traceback.print_exc()
        return original(text, *args)

    mission_loop.one_line = one_line_with_traceback  # show what the run's "error" hides
    case = cf.case_from_id(case_id)
    try:
        print(cf.replay(case, run_seconds or None))
    except cf.RunError as exc:
        print(f"run ended with failure cause error: {exc}")
        return 1
    except Exception as exc:
        if isinstance(exc, cf.UserError) and cf.message_problem(str(exc)) is None:
            print(f"rejected: {exc}")
            return 0
        traceback.print_exc()
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="number of cases (1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random cases (0)")
    parser.add_argument(
        "--run-seconds", type=float, default=20.0,
        help="simulate each accepted case this long (20; 0 = load only)",
    )  # fmt: skip
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, help="write the JSON report here")
    parser.add_argument("--timeout", type=float, help="per-case limit [s] (30 load, 120 run)")
    parser.add_argument("--replay", metavar="CASE_ID", help="rerun one case with a traceback")
    args = parser.parse_args(argv)
    if args.replay:
        return replay(args.replay, args.run_seconds)
    if args.cases < 1 or args.workers < 1:
        parser.error("--cases and --workers must be >= 1")
    if args.run_seconds and args.run_seconds < 1.0:  # simulation.duration_s >= 1 s
        parser.error("--run-seconds must be 0 (load only) or at least 1")
    timeout_s = args.timeout or (cf.RUN_TIMEOUT_S if args.run_seconds else cf.LOAD_TIMEOUT_S)
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")  # one thread per worker: the workers are the cores
    os.environ.setdefault("MPLBACKEND", "Agg")
    ids = cf.case_ids(args.cases, args.seed)
    start = time.monotonic()
    results = run_cases(ids, args.workers, args.run_seconds, timeout_s)
    doc = report(ids, results, time.monotonic() - start)
    doc["args"] = {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}
    if args.out:
        args.out.write_text(json.dumps(doc, indent=1, ensure_ascii=True) + "\n")
        print(f"\nwrote {args.out}")
    return 1 if any(doc["counts"].get(k) for k in cf.DEFECTS) else 0


if __name__ == "__main__":
    sys.exit(main())
