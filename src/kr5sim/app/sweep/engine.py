"""Run a sweep's runs on local processes or a dask cluster, streaming their rows to the table.

Runs go to the workers in chunks (about a second of runs each); rows are written as chunks finish and
sorted at the end (`results.RowWriter`). A worker that dies (a crash in MuJoCo, a user controller's
`os._exit`) costs its chunk one retry, run by run in a fresh process: a run that kills that one too
becomes an "error" row. Ctrl-C stops the workers and keeps what was written: resume it with
`resume=True`.
"""

from __future__ import annotations

import importlib
import math
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from kr5sim.app.sweep.execute import execute
from kr5sim.app.sweep.results import RowWriter, read_rows, stream_path
from kr5sim.errors import InputError

Run = dict[str, Any]
Row = dict[str, Any]
Execute = Callable[[Run], Row]
Progress = Callable[[int, int, Row], None]  # (rows done, rows in all, the row just written)

ENGINES = ("local", "dask")
CHUNK_S = 1.0  # [s] of runs per chunk, by default
RESUME_KEYS = ("spec_digest", "versions", "kr5sim_version", "mujoco_version", "numpy_version")
DIED = "the worker process died (twice)"
DASK_NEEDS = "the dask engine needs dask.distributed: pip install 'kr5sim[sweep]'"


def usable_cores() -> int:
    """The cores this process may run on (its affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _run_chunk(runs: Sequence[Run], execute_fn: Execute = execute) -> list[Row]:
    """A worker's task: the rows of a chunk of runs."""
    return [execute_fn(run) for run in runs]


def _died(run: Run) -> Row:
    """The row of a run that killed its worker twice."""
    path = run.get("path")
    label = path.get("label") if isinstance(path, dict) else path
    return {**run, "path": label, "status": "error", "message": DIED}


def _chunks(runs: Sequence[Run], size: int) -> list[list[Run]]:
    return [list(runs[k : k + size]) for k in range(0, len(runs), size)]


def _context() -> Any:
    return multiprocessing.get_context("fork" if sys.platform.startswith("linux") else "spawn")


def _quiet_worker() -> None:
    """A pool worker leaves Ctrl-C to the parent, which stops it (no traceback from each worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=_quiet_worker)


def _stop(pool: ProcessPoolExecutor, futures: Iterable[Future[Any]]) -> None:
    """Cancel what has not started and end the pool's processes (ours) without waiting."""
    for future in futures:
        future.cancel()
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()


def _local(chunks: list[list[Run]], workers: int, execute_fn: Execute, emit: Callable[[Row], None]) -> int:
    """Run the chunks on a process pool, at most `workers` at a time; returns how many pools broke."""
    broken, suspects, queue = 0, [], list(reversed(chunks))
    while queue:
        pool = _pool(min(workers, len(queue)))
        running: dict[Future[list[Row]], list[Run]] = {}
        try:
            while queue or running:
                while queue and len(running) < workers:
                    chunk = queue.pop()
                    running[pool.submit(_run_chunk, chunk, execute_fn)] = chunk
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                lost = any(isinstance(f.exception(), BrokenProcessPool) for f in finished)
                for future in finished if not lost else list(running):
                    if future.done() and future.exception() is None:
                        for row in future.result():
                            emit(row)
                    elif lost:  # every chunk in flight is lost with the pool
                        suspects += running[future]
                    else:
                        future.result()  # raises the chunk's exception
                    del running[future]
                if lost:
                    broken += 1
                    break
        except BaseException:
            _stop(pool, running)
            raise
        pool.shutdown(wait=not lost)
    return broken + _isolated(suspects, execute_fn, emit)


def _isolated(runs: list[Run], execute_fn: Execute, emit: Callable[[Row], None]) -> int:
    """Retry runs whose worker died, one by one in a process of their own; a run that kills it too is
    an "error" row. Returns how many processes died."""
    died, pool = 0, None
    try:
        for run in sorted(runs, key=lambda r: r["index"]):
            pool = pool or _pool(1)
            future = pool.submit(_run_chunk, [run], execute_fn)
            try:
                rows = future.result()
            except BrokenProcessPool:
                died += 1
                pool.shutdown(wait=True)
                pool, rows = None, [_died(run)]
            for row in rows:
                emit(row)
    except BaseException:
        if pool is not None:
            _stop(pool, ())
        raise
    if pool is not None:
        pool.shutdown(wait=True)
    return died


def _dask(
    chunks: list[list[Run]],
    workers: int,
    scheduler: str | None,
    execute_fn: Execute,
    emit: Callable[[Row], None],
) -> int:
    """Run the chunks on a dask cluster (`scheduler`, $DASK_SCHEDULER_ADDRESS, else a LocalCluster of
    `workers` processes); a chunk whose workers died is retried run by run, then given "error" rows."""
    try:
        distributed: Any = importlib.import_module("distributed")
    except ImportError:
        raise InputError(DASK_NEEDS) from None
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    failed = 0
    with ExitStack() as stack:
        if address:
            client = stack.enter_context(distributed.Client(address))
        else:
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=":0")  # fmt: skip
            stack.enter_context(cluster)
            client = stack.enter_context(distributed.Client(cluster))
        futures = {client.submit(_run_chunk, chunk, execute_fn, pure=False): (chunk, 1) for chunk in chunks}
        pending = distributed.as_completed(list(futures))
        try:
            for future in pending:
                chunk, attempt = futures.pop(future)
                try:
                    rows = future.result()
                except distributed.KilledWorker:
                    failed += 1
                    if attempt == 1:
                        for run in chunk:
                            retry = client.submit(_run_chunk, [run], execute_fn, pure=False)
                            futures[retry] = ([run], 2)
                            pending.add(retry)
                        continue
                    rows = [_died(run) for run in chunk]
                for row in rows:
                    emit(row)
        except BaseException:
            client.cancel(list(futures))
            raise
    return failed


def _resumed(out: Path, meta: dict[str, Any]) -> list[Row]:
    """The rows `out` (or its partial stream) has, refusing a table of another spec or versions."""
    stream = stream_path(out)
    source = stream if stream.exists() else out
    if not source.exists():
        return []
    found, rows = read_rows(source)
    for key in RESUME_KEYS:
        if found.get(key) != meta.get(key):
            raise InputError(
                f"cannot resume {out}: its {key} is {found.get(key)!r}, this sweep's {meta.get(key)!r}; "
                "run the same spec with the same versions, or write a new file"
            )
    return rows


def _chunk_size(first_s: float, todo: int, workers: int) -> int:
    """About `CHUNK_S` of runs (the first took `first_s`), and no fewer chunks than twice the
    workers where there are runs enough."""
    size = max(1, int(CHUNK_S / max(first_s, 1e-3)))
    return max(1, min(size, math.ceil(todo / (2 * workers))))


def _check(workers: int | None, engine: str, chunk: int | None) -> int:
    """The number of workers (None: the usable cores), once the arguments are checked."""
    if engine not in ENGINES:
        raise InputError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}", arg="engine")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise InputError("give a whole number of runs per task, at least 1", arg="chunk", value=chunk)
    if workers is None:
        return usable_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError("give a whole number of processes, at least 1", arg="workers", value=workers)
    return workers


def run_sweep(
    runs: Sequence[Run],
    out: str | Path,
    meta: dict[str, Any],
    workers: int | None = None,
    engine: str = "local",
    scheduler: str | None = None,
    chunk: int | None = None,
    resume: bool = False,
    progress: Progress | None = None,
    execute_fn: Execute = execute,
) -> dict[str, Any]:
    """Run `runs` (`spec.expand`'s dicts, each with a unique `index`) and write their table to `out`.

    Args:
        meta: the table's header (spec name, `spec_digest`, seed, versions, run count); `resume`
            refuses a table whose `RESUME_KEYS` differ.
        workers: processes (None: the usable cores; 1: in this process, no pool); with dask and no
            scheduler, the LocalCluster's.
        engine: "local" (a process pool) or "dask" (`scheduler`, $DASK_SCHEDULER_ADDRESS, else a
            LocalCluster).
        chunk: runs per task (None: about a second's, timed on the first run).
        resume: keep the rows `out` has and run the others.
        progress: called after each row with (rows done, rows in all, the row).
        execute_fn: one run to its row (picklable: a module's function).
    Returns:
        {"runs", "done" (run now), "skipped" (there already), "failed_workers", "digest", "wall_s"}.
    """
    tic = time.perf_counter()
    workers = _check(workers, engine, chunk)
    out = Path(out)
    previous = _resumed(out, meta) if resume else []
    with RowWriter(out, meta, previous) as writer:
        skipped = len(writer.done)
        todo = [run for run in runs if run["index"] not in writer.done]

        def emit(row: Row) -> None:
            writer.write(row)
            if progress is not None:
                progress(len(writer.done), len(runs), row)

        failed, rest = 0, todo
        if engine == "local" and workers == 1:
            for run in todo:
                emit(execute_fn(run))
            rest = []
        elif todo and chunk is None:  # time the first run here
            first = time.perf_counter()
            emit(execute_fn(todo[0]))
            chunk, rest = _chunk_size(time.perf_counter() - first, len(todo) - 1, workers), todo[1:]
        if rest:
            chunks = _chunks(rest, chunk or 1)
            if engine == "dask":
                failed = _dask(chunks, workers, scheduler, execute_fn, emit)
            else:
                failed = _local(chunks, workers, execute_fn, emit)
        final = writer.finish()
    return {"runs": len(runs), "done": len(todo), "skipped": skipped, "failed_workers": failed,
            "digest": final["digest"], "wall_s": time.perf_counter() - tic}  # fmt: skip
