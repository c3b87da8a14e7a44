"""The sweep engine: a run's row and status, the table streamed and sorted, dead workers, resume,
Ctrl-C, and the same digest from one worker, a pool and dask."""

from __future__ import annotations

import functools
import math
import os
import sys
import warnings
from pathlib import Path
from typing import Any, ClassVar

import pytest

from kr5sim.app.sweep import engine, results
from kr5sim.app.sweep.engine import DIED, run_sweep
from kr5sim.app.sweep.execute import execute, status_of
from kr5sim.app.sweep.results import COLUMNS, RowWriter, digest, read_rows
from kr5sim.errors import (
    CollisionError,
    ContactError,
    ControllerError,
    DivergedError,
    InfeasibleError,
    InputError,
    PlanningError,
    SimulationError,
    UnreachableError,
)
from kr5sim.experiment import RunConfig

META = {"spec": "test", "spec_digest": "d" * 16, "seed": 0, "versions": {"kr5sim": "0"}, "runs": 10}


def _runs(n: int, **extra: Any) -> list[dict[str, Any]]:
    return [
        {
            "index": i,
            "path": {"kind": "builtin", "name": "line", "label": "line"},
            "planner": "analytic",
            "rate": 25 + i,
            "run_id": f"{i:016x}",
            **extra,
        }
        for i in range(n)
    ]


def fake_execute(run: dict[str, Any]) -> dict[str, Any]:
    """Deterministic, but for kernel-like noise at 1e-13 and the provenance."""
    i, noise = run["index"], 1e-13 * (os.getpid() % 7)
    return {
        "index": i,
        "run_id": run["run_id"],
        "path": run["path"]["label"],
        "planner": run["planner"],
        "rate": run["rate"],
        "status": "ok",
        "message": "",
        "pos_err_max_mm": 0.1 * i + noise,
        "torque_saturated": i % 2 == 0,
        "contact_steps": i,
        "wall_s": 1e-3,
        "pid": os.getpid(),
    }


def dying_execute(run: dict[str, Any]) -> dict[str, Any]:
    if run["index"] == 3:
        os._exit(1)
    return fake_execute(run)


def interrupt_at(rows: int) -> Any:
    """A progress callback that is Ctrl-C once `rows` rows are written (the parent's interrupt)."""

    def progress(done: int, total: int, row: dict[str, Any]) -> None:
        if done == rows:
            raise KeyboardInterrupt

    return progress


def checking_execute(run: dict[str, Any]) -> dict[str, Any]:
    """Says in its message how many rows the table had on disk when it ran."""
    _, rows = read_rows(run["check_file"])
    return {**fake_execute(run), "message": str(len(rows))}


def local_config(run: dict[str, Any]) -> RunConfig:
    return RunConfig(path=str(run["path"]["name"]), planner=run["planner"], rate=run["rate"])


real_execute = functools.partial(execute, config_of=local_config)


def _real_runs() -> list[dict[str, Any]]:
    return [
        {
            "index": i,
            "path": {"kind": "builtin", "name": "line", "label": "line"},
            "planner": planner,
            "rate": rate,
            "run_id": f"{i:016x}",
        }
        for i, (planner, rate) in enumerate([(p, r) for p in ("analytic", "jacobian") for r in (25, 50)])
    ]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The digest of 10 fake runs in one process."""
    return str(
        run_sweep(
            _runs(10), tmp_path_factory.mktemp("full") / "t.csv", META, workers=1, execute_fn=fake_execute
        )["digest"]
    )


# -- one run ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("exc", "status"),
    [
        (UnreachableError("outside the shell", 3), "unreachable"),
        (CollisionError("the arm hits the floor", 2), "collision"),
        (PlanningError("singular Jacobian", 1), "planning"),
        (ContactError("collision: link3 hits floor at t = 1 s"), "collision"),
        (InfeasibleError("infeasible: joint 2 moves at 400 deg/s"), "infeasible"),
        (DivergedError("diverged: the state is not finite"), "diverged"),
        (ControllerError("controller 'mine' at tick 3: raised"), "controller"),
        (SimulationError("diverged: a plain SimulationError, whatever its words"), "error"),
        (InputError("bad rate", arg="rate"), "input"),
        (RuntimeError("boom\n  with a second line " + "x" * 400), "error"),
    ],
)
def test_a_failed_run_is_a_row_with_its_status(
    monkeypatch: pytest.MonkeyPatch, exc: Exception, status: str
) -> None:
    def failing(*args: Any, **kwargs: Any) -> None:
        warnings.warn("inside the run", stacklevel=1)
        raise exc

    monkeypatch.setattr("kr5sim.experiment.run", failing)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        row = execute(_runs(1)[0], config_of=local_config)
    assert not caught, "warnings inside a run are silenced"
    assert status_of(exc) == status and row["status"] == status and status in results.STATUSES
    assert list(row) == list(COLUMNS)
    assert "\n" not in row["message"] and 0 < len(row["message"]) <= 300
    assert row["path"] == "line" and row["planner"] == "analytic" and row["rate"] == 25.0
    assert row["speed"] is None and math.isnan(row["pos_err_max_mm"]) and row["contact_steps"] is None
    assert row["host"] and row["pid"] == os.getpid() and row["mujoco_version"] and row["wall_s"] >= 0


def test_a_simulation_error_keeps_the_summary_of_its_log(monkeypatch: pytest.MonkeyPatch) -> None:
    class Log:
        summary: ClassVar[dict[str, Any]] = {
            "pos_err_max_mm": 12.5,
            "torque_saturated": True,
            "contacts": {"steps": 4},
        }

    def failing(*args: Any, **kwargs: Any) -> None:
        raise DivergedError("diverged: the end-effector is 12.5 mm off", Log())

    monkeypatch.setattr("kr5sim.experiment.run", failing)
    row = execute(_runs(1)[0], config_of=local_config)
    assert (row["status"], row["pos_err_max_mm"], row["torque_saturated"], row["contact_steps"]) == (
        "diverged",
        12.5,
        True,
        4,
    )


def test_the_spec_module_gives_path_and_arguments_by_default() -> None:
    pytest.importorskip("kr5sim.app.sweep.spec")
    row = execute({**_runs(1)[0], "rate": 50.0, "speed": 0.5})
    assert (row["status"], row["rate"], row["speed"]) == ("ok", 50.0, 0.5)
    assert 0 < row["pos_err_max_mm"] < 5 and row["contact_steps"] == 0 and row["torque_saturated"] is False


def test_keyboard_interrupt_is_not_a_row(monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr("kr5sim.experiment.run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        execute(_runs(1)[0], config_of=local_config)


# -- the table -------------------------------------------------------------------------------------


def test_rows_are_on_disk_as_they_finish_and_sorted_at_the_end(tmp_path: Path) -> None:
    """Each row is flushed before the next task starts (one run a task); the end sorts them."""
    out, seen = tmp_path / "t.csv", []

    def progress(done: int, total: int, row: dict[str, Any]) -> None:
        seen.append((done, total, row["index"]))

    summary = run_sweep(
        _runs(6, check_file=str(results.stream_path(out))),
        out,
        META,
        1,
        chunk=1,
        execute_fn=checking_execute,
        progress=progress,
    )
    assert seen == [(i + 1, 6, i) for i in range(6)]
    meta, rows = read_rows(out)
    assert [r["message"] for r in rows] == [str(i) for i in range(6)]  # run k saw the k rows before it
    assert meta["digest"] == summary["digest"] == digest(rows) and meta["spec_digest"] == META["spec_digest"]
    assert out.read_text().startswith("# kr5sim sweep {")


def test_the_digest_ignores_provenance_and_float_noise() -> None:
    rows = [results.normalize(fake_execute(run)) for run in _runs(3)]
    noisy = [{**r, "pos_err_max_mm": r["pos_err_max_mm"] * (1 + 1e-13), "pid": 1, "host": "x"} for r in rows]
    assert digest(rows) == digest(list(reversed(noisy)))
    assert digest(rows) != digest([{**rows[0], "status": "error"}, *rows[1:]])


def test_a_dead_worker_costs_one_retry_then_the_run_is_an_error(tmp_path: Path, uninterrupted: str) -> None:
    out = tmp_path / "t.csv"
    summary = run_sweep(_runs(10), out, META, workers=2, chunk=2, execute_fn=dying_execute)
    _, rows = read_rows(out)
    assert [r["index"] for r in rows] == list(range(10))
    assert [(r["status"], r["message"]) for r in rows if r["index"] == 3] == [
        ("error", f"{DIED}: exited with code 1")
    ]
    assert all(r["status"] == "ok" for r in rows if r["index"] != 3)
    assert summary["failed_workers"] == 2 and summary["done"] == 10


@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_leaves_a_table_to_resume(tmp_path: Path, uninterrupted: str, workers: int) -> None:
    """Ctrl-C after 5 rows keeps them; a row cut short is dropped; resume gives the same digest."""
    out = tmp_path / "t.csv"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(
            _runs(10), out, META, workers=workers, chunk=1, execute_fn=fake_execute, progress=interrupt_at(5)
        )
    _, before = read_rows(results.stream_path(out))
    assert len(before) == 5
    with results.stream_path(out).open("a") as fh:
        fh.write("7,0000000000000007,li")  # a row cut short by a crash
    summary = run_sweep(_runs(10), out, META, workers=2, chunk=2, resume=True, execute_fn=fake_execute)
    _, after = read_rows(out)
    assert summary["digest"] == uninterrupted and summary["skipped"] == len(before)
    assert summary["done"] == 10 - len(before)
    kept = {r["index"]: r for r in after}
    assert all(repr(kept[r["index"]]) == repr(r) for r in before)  # provenance too: nothing is redone


def test_resume_refuses_another_spec(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    run_sweep(_runs(2), out, META, workers=1, execute_fn=fake_execute)
    with pytest.raises(InputError, match=r"spec_digest"):
        run_sweep(_runs(2), out, {**META, "spec_digest": "e" * 16}, resume=True, execute_fn=fake_execute)
    assert run_sweep(_runs(3), out, META, workers=1, resume=True, execute_fn=fake_execute)["skipped"] == 2


def test_bad_arguments_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="engine"):
        run_sweep(_runs(1), tmp_path / "t.csv", META, engine="spark")
    with pytest.raises(InputError, match="workers"):
        run_sweep(_runs(1), tmp_path / "t.csv", META, workers=0)
    with pytest.raises(InputError, match=r"\.csv or \.parquet"):
        RowWriter(tmp_path / "t.txt", META)
    assert engine.usable_cores() == len(os.sched_getaffinity(0))


def test_the_same_digest_from_one_process_and_a_pool(tmp_path: Path, uninterrupted: str) -> None:
    assert (
        run_sweep(_runs(10), tmp_path / "a.csv", META, workers=2, execute_fn=fake_execute)["digest"]
        == uninterrupted
    )
    one = run_sweep(_real_runs(), tmp_path / "one.csv", META, workers=1, execute_fn=real_execute)
    two = run_sweep(_real_runs(), tmp_path / "two.csv", META, workers=2, chunk=1, execute_fn=real_execute)
    _, rows = read_rows(tmp_path / "two.csv")
    assert [r["status"] for r in rows] == ["ok"] * 4 and rows[0]["pos_err_max_mm"] < 1.0
    assert one["digest"] == two["digest"]


# -- the extras ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_dask_gives_the_same_digest(tmp_path: Path, uninterrupted: str) -> None:
    pytest.importorskip("distributed")
    fake = run_sweep(_runs(10), tmp_path / "f.csv", META, workers=2, engine="dask", execute_fn=fake_execute)
    assert fake["digest"] == uninterrupted
    one = run_sweep(_real_runs(), tmp_path / "one.csv", META, workers=1, execute_fn=real_execute)
    dask = run_sweep(
        _real_runs(), tmp_path / "d.csv", META, workers=2, engine="dask", chunk=1, execute_fn=real_execute
    )
    assert dask["digest"] == one["digest"]


def test_parquet_round_trip(tmp_path: Path, uninterrupted: str) -> None:
    pytest.importorskip("pyarrow")
    out = tmp_path / "t.parquet"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_runs(10), out, META, workers=1, execute_fn=fake_execute, progress=interrupt_at(5))
    assert results.stream_path(out).exists() and not out.exists()
    summary = run_sweep(_runs(10), out, META, workers=1, resume=True, execute_fn=fake_execute)
    meta, rows = read_rows(out)
    assert summary["digest"] == meta["digest"] == digest(rows) == uninterrupted
    assert not results.stream_path(out).exists() and rows[2]["torque_saturated"] is True


def test_missing_extras_say_what_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(InputError, match=r"parquet output needs pyarrow: pip install 'kr5sim\[sweep\]'"):
        run_sweep(_runs(1), tmp_path / "t.parquet", META, workers=1, execute_fn=fake_execute)
    with pytest.raises(
        InputError, match=r"the dask engine needs dask.distributed: pip install 'kr5sim\[sweep\]'"
    ):
        run_sweep(_runs(3), tmp_path / "t.csv", META, engine="dask", chunk=1, execute_fn=fake_execute)
