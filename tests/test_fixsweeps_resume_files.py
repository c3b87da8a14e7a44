"""`--resume` after an edit of a file the spec names (a task file, a tool file) runs exactly the rows
that read it again: a run's run_id hashes every file it reads by name."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kr5sim.app.sweep import engine, execute, results, spec

ROOT = Path(__file__).resolve().parents[1]
TASK = (ROOT / "examples" / "paper_line.toml").read_text(encoding="utf-8")

SPEC = """
name = "edited files"
[[paths]]
task = "a.toml"
[[paths]]
task = "b.toml"
[[methods]]
planner = "analytic"
[axes]
rate = [10, 20]
"""

MARK = ["first"]  # the message of the rows a sweep runs (a worker is a fork: it sees the value at fork)


def fake_execute(run: dict[str, Any]) -> dict[str, Any]:
    """A run's row without running it: status ok, the message `MARK` (which sweep made the row)."""
    return execute.failed_row(run, "ok", MARK[0])


def _sweep(folder: Path, resume: bool) -> dict[int, dict[str, Any]]:
    loaded = spec.load_spec(folder / "spec.toml")
    runs = spec.expand(loaded)
    meta = {"name": loaded.name, "spec": str(loaded.file), "spec_digest": loaded.digest, "seed": 0}
    out = folder / "out.csv"
    engine.run_sweep(
        runs,
        out,
        {**meta, "runs": len(runs)},
        workers=1,
        chunk=4,
        resume=resume,
        execute_fn=fake_execute,
        notify=lambda note: None,
    )
    return {row["index"]: row for row in results.read_rows(out)[1]}


def test_an_edited_task_file_runs_its_rows_again_on_resume(tmp_path: Path) -> None:
    """Two task files x two rates, then b.toml edited (a comment) and --resume: b's two rows run again
    with new run_ids, a's two rows are kept as they were."""
    (tmp_path / "spec.toml").write_text(SPEC, encoding="utf-8")
    for name in ("a.toml", "b.toml"):
        (tmp_path / name).write_text(TASK, encoding="utf-8")
    MARK[0] = "first"
    before = _sweep(tmp_path, resume=False)
    (tmp_path / "b.toml").write_text(TASK + "\n# edited\n", encoding="utf-8")
    MARK[0] = "second"
    after = _sweep(tmp_path, resume=True)
    rerun = sorted(i for i, row in after.items() if row["message"] == "second")
    assert rerun == [2, 3]  # paths outermost: b.toml's runs are 2 and 3
    assert all(after[i]["run_id"] != before[i]["run_id"] for i in rerun)
    assert all(after[i]["run_id"] == before[i]["run_id"] for i in (0, 1))


def test_run_ids_hash_the_tool_file_and_stay_for_runs_without_files(tmp_path: Path) -> None:
    """A tool .toml's bytes are part of its runs' ids; a run that reads no file keeps the id of the
    run's values alone (the ids of earlier results stay valid)."""
    tool = tmp_path / "tool.toml"
    tool.write_text("name = 'x'\n", encoding="utf-8")
    run = {"path": {"kind": "builtin", "name": "line", "label": "line"}, "tool": str(tool)}
    first = spec.run_id(run)
    tool.write_text("name = 'y'\n", encoding="utf-8")
    assert spec.run_id(run) != first
    plain = {"path": {"kind": "builtin", "name": "line", "label": "line"}, "planner": "analytic"}
    assert spec.run_id(plain) == spec.run_id(plain, {"unrelated": "0" * 64})
