"""Run a sweep's jobs on local worker processes or on a Dask cluster, streaming rows to disk.

Output folder layout:

- ``rows.jsonl``: one JSON row per finished job (:mod:`app.sweeps.jobs`), appended and flushed
  as each job finishes, in completion order; a line is written whole or (after a hard kill)
  cut short, and a cut-short last line is dropped on ``--resume``;
- ``failures/KEY.toml`` and ``failures/KEY.trace.csv``: every run that collided, fell, got
  stuck or was blocked, as a scene ``stepsafe play`` replays, and the trace it gave
  (``stepsafe play KEY.toml --out o`` writes an identical ``o/trace.csv``);
- ``traces/KEY.toml`` and ``traces/KEY.trace.csv``: the same for every other run, only when
  the jobs ask for every trace (``--traces all``); no trace is held in memory;
- ``runs.jsonl``: one line per invocation (workers, scheduler, jobs done, elapsed, rate).

Local runs use a ``multiprocessing`` pool of spawned processes (one job at a time each, SIGINT
ignored in the workers so Ctrl-C reaches only this process, which writes what finished and
terminates the pool). With ``scheduler`` the jobs go to an existing Dask distributed cluster
(``Client(address)``; the workers must import the same stepsafe). SIGINT and SIGTERM stop a run
with every finished row on disk; ``resume=True`` skips the jobs already in ``rows.jsonl``.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from app.runs.progress import Progress
from app.sweeps.jobs import Job, base_row, run_job
from controllers.errors import StepsafeError

ROWS = "rows.jsonl"
FAILURES = "failures"
TRACES = "traces"
RUNS = "runs.jsonl"


class SweepProgress(Progress):
    """The progress bar plus collisions so far; without a terminal, a plain line every
    ``log_every`` seconds (so logs show progress too)."""

    def __init__(self, total: int, *, stream: TextIO | None = None, log_every: float = 30.0):
        super().__init__(total, label="sweep", unit="scenes", stream=stream)
        self.collided = 0
        self.errors = 0
        self.log_every = log_every
        self.last_log = time.monotonic()

    def line(self, now: float | None = None) -> str:
        text = super().line(now) + f"  collisions {self.collided}"
        return text + (f"  errors {self.errors}" if self.errors else "")

    def add(self, row: dict[str, Any]) -> None:
        self.collided += bool(row.get("collisions"))
        self.errors += row.get("error") is not None
        self.update(self.done + 1)
        now = time.monotonic()
        if not self.enabled and now - self.last_log >= self.log_every:
            self.last_log = now
            self.stream.write(self.line(now) + "\n")
            self.stream.flush()


def read_rows(out: Path, *, repair: bool = False) -> list[dict[str, Any]]:
    """The rows in ``out/rows.jsonl``. A cut-short last line (a hard kill mid-write) is
    skipped, and with ``repair`` removed from the file; any other bad line is an error."""
    path = out / ROWS
    if not path.exists():
        return []
    data = path.read_bytes()
    rows, good = [], 0
    lines = data.split(b"\n")
    for i, line in enumerate(lines):
        if not line.strip():
            good += len(line) + 1
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            if i == len(lines) - 1:  # the unterminated last line
                if repair:
                    with open(path, "r+b") as f:
                        f.truncate(good)
                break
            raise StepsafeError(f"{path}: line {i + 1}: not a JSON row") from None
        good += len(line) + 1
    return rows


class RowLog:
    """Appends rows to ``rows.jsonl`` (one ``write`` and flush per row) and saves failures."""

    def __init__(self, out: Path) -> None:
        self.out = out
        out.mkdir(parents=True, exist_ok=True)
        self.file = open(out / ROWS, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def add(self, job: Job, row: dict[str, Any], trace_csv: str | None, failed: bool) -> None:
        if trace_csv is not None:
            name = FAILURES if failed else TRACES
            folder = self.out / name
            folder.mkdir(exist_ok=True)
            _atomic_write(folder / f"{job.key}.toml", job.scene_toml)
            _atomic_write(folder / f"{job.key}.trace.csv", trace_csv)
            row = {**row, "saved": f"{name}/{job.key}.toml"}
        self.file.write(json.dumps(row, allow_nan=False) + "\n")
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def pending(jobs: list[Job], out: Path, *, resume: bool) -> list[Job]:
    """The jobs still to run. Without ``resume`` the folder must hold no rows; with it, a row
    whose key matches a job but whose scene hash does not is an error (another sweep's rows)."""
    counts = Counter(j.key for j in jobs)
    dup = next((k for k, c in counts.items() if c > 1), None)
    if dup is not None:
        raise StepsafeError(f"job key {dup} appears twice (the same scene listed twice?)")
    rows = read_rows(out, repair=resume)
    if rows and not resume:
        raise StepsafeError(
            f"{out / ROWS}: already holds {len(rows)} rows (use --resume, or another --out)"
        )
    by_key = {j.key: j for j in jobs}
    done = set()
    for r in rows:
        job = by_key.get(r.get("key"))
        if job is not None and r.get("scene_hash") != job.scene_hash:
            raise StepsafeError(
                f"{out / ROWS}: row {r['key']} has scene hash {r.get('scene_hash')}, this "
                f"sweep has {job.scene_hash}: the rows come from another sweep (use another --out)"
            )
        done.add(r.get("key"))
    return [j for j in jobs if j.key not in done]


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local(jobs: list[Job], workers: int) -> Iterator[tuple[Job, dict[str, Any]]]:
    import multiprocessing as mp

    by_key = {j.key: j for j in jobs}
    pool = mp.get_context("spawn").Pool(workers, initializer=_ignore_sigint)
    try:
        for result in pool.imap_unordered(run_job, jobs, chunksize=1):
            yield by_key[result["row"]["key"]], result
        pool.close()
    finally:
        pool.terminate()  # on an interrupt: stop the runs in flight (their rows are not done)
        pool.join()


def _dask(jobs: list[Job], scheduler: str) -> Iterator[tuple[Job, dict[str, Any]]]:
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise StepsafeError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    futures: list = []
    try:
        futures = client.map(run_job, jobs, key=[f"sweep-{j.key}" for j in jobs], pure=False)
        job_of = {f.key: j for f, j in zip(futures, jobs, strict=True)}
        for future in as_completed(futures):
            job = job_of[future.key]
            try:
                result = future.result()
            except Exception as exc:  # e.g. a worker died running it
                result = {"row": _lost(job, exc), "trace_csv": None, "failed": False}
            future.release()
            yield job, result
    finally:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        client.close()


def _lost(job: Job, exc: BaseException) -> dict[str, Any]:
    return {**base_row(job), "error": f"{type(exc).__name__}: {exc}", "success": False}


def _on_signal(signum: int, frame: Any) -> None:
    """SIGINT or SIGTERM: stop the run like Ctrl-C; further signals wait until it has stopped
    (so the clean-up that writes the finished rows is not itself interrupted)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


@dataclass
class RunResult:
    total: int
    skipped: int
    done: int
    elapsed_s: float
    interrupted: bool


def run_sweep(
    jobs: list[Job],
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    stream: TextIO | None = None,
) -> RunResult:
    """Run ``jobs`` into ``out`` (layout in the module docstring); return what was done.

    ``workers`` local processes (default: the number of cores), or the Dask cluster at
    ``scheduler``. An interrupt (SIGINT, SIGTERM) returns with ``interrupted = True``.
    """
    stream = stream if stream is not None else sys.stderr
    todo = pending(jobs, out, resume=resume)
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise StepsafeError(f"--workers = {workers}: must be >= 1")
    log = RowLog(out)
    bar = SweepProgress(len(todo), stream=stream)
    t0, done, interrupted = time.perf_counter(), 0, False
    main = threading.current_thread() is threading.main_thread()  # signals: main thread only
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)} if main else {}
    source = None
    try:
        if todo:
            source = _dask(todo, scheduler) if scheduler else _local(todo, min(workers, len(todo)))
            for job, result in source:
                log.add(job, result["row"], result["trace_csv"], result["failed"])
                done += 1
                bar.add(result["row"])
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if source is not None:
            source.close()  # stops the pool or cancels the cluster's futures
        log.close()
        for s, handler in old.items():
            signal.signal(s, handler)
        bar.close()
    elapsed = time.perf_counter() - t0
    record = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(time.time() - elapsed)),
        "workers": None if scheduler else workers,
        "scheduler": scheduler,
        "jobs": len(jobs),
        "skipped": len(jobs) - len(todo),
        "done": done,
        "elapsed_s": round(elapsed, 3),
        "scenes_per_s": round(done / elapsed, 3) if elapsed > 0 else None,
        "interrupted": interrupted,
    }
    with open(out / RUNS, "a", encoding="utf-8") as f:
        f.write(json.dumps(record) + "\n")
    return RunResult(len(jobs), len(jobs) - len(todo), done, elapsed, interrupted)
