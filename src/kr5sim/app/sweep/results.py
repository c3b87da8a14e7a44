"""A sweep's table: one row per run, streamed to CSV as runs finish, then rewritten sorted by index.

A CSV starts with `# kr5sim sweep {meta}` (JSON: the spec's name and digest, seed, versions, run
count; once finished also `digest` and `rows`), then the header row (`COLUMNS`). Until `finish`, rows
are appended in the order they complete and flushed one by one, so a crash loses at most the runs in
flight and the file can be resumed. A `.parquet` table (pyarrow) is streamed to `<out>.partial.csv`
and converted at `finish`, the meta in its schema's metadata.

`digest` hashes the rows sorted by index without the `PROVENANCE` columns, floats to 9 significant
digits and 1e-9: the same sweep gives the same digest on any number of workers or machines.
"""

from __future__ import annotations

import csv
import hashlib
import importlib
import io
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from kr5sim.errors import InputError
from kr5sim.files import StagedSet, check_folder

MAGIC = "# kr5sim sweep "
INPUTS = ("planner", "controller", "criterion", "rate", "speed", "accel", "interp", "servo", "tool",
          "payload", "plant")  # fmt: skip
METRICS = ("pos_err_max_mm", "pos_err_rms_mm", "pos_err_final_mm", "ori_err_max_deg", "planner_err_max_mm",
           "joint_speed_peak_ratio", "torque_peak_ratio", "torque_saturated", "infeasible_steps",
           "path_duration_s", "sim_time_s", "contact_steps")  # fmt: skip
PROVENANCE = ("wall_s", "host", "pid", "kr5sim_version", "mujoco_version", "numpy_version")
COLUMNS = ("index", "run_id", "path", *INPUTS, "status", "message", *METRICS, *PROVENANCE)
DIGESTED = tuple(c for c in COLUMNS if c not in PROVENANCE)
STATUSES = ("ok", "unreachable", "planning", "collision", "infeasible", "diverged", "controller", "input",
            "error")  # fmt: skip

INTS = {"index", "pid", "infeasible_steps", "contact_steps"}
FLOATS = {"rate", "speed", "accel", "wall_s"} | set(METRICS) - INTS - {"torque_saturated"}
BOOLS = {"torque_saturated"}  # every other column is text (a dict or list of the spec as JSON)
PARQUET_NEEDS = "parquet output needs pyarrow: pip install 'kr5sim[sweep]' (or write .csv)"


def _coerce(column: str, value: Any) -> Any:
    """`value` as its column holds it: int, float, bool or text (None: empty; NaN for a float)."""
    if value is None or value == "" or (isinstance(value, float) and math.isnan(value)):
        return math.nan if column in FLOATS and column in METRICS else None
    try:
        if column in INTS:
            return int(value)
        if column in FLOATS:
            return float(value)
        if column in BOOLS:
            return value.strip().lower() in ("true", "1") if isinstance(value, str) else bool(value)
    except (TypeError, ValueError):
        pass  # kept as text: the digest and the table still show it
    if isinstance(value, str):
        return value
    if isinstance(value, dict | list | tuple):
        return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return _text(value)


def normalize(row: dict[str, Any]) -> dict[str, Any]:
    """A row with exactly `COLUMNS`, each value of its column's kind (as `read_rows` gives them back)."""
    return {c: _coerce(c, row.get(c)) for c in COLUMNS}


def _text(value: Any) -> str:
    """A cell as the CSV stores it (floats in full: `repr`)."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _canonical(value: Any) -> str:
    """A cell as the digest reads it: floats to 9 significant digits and to 1e-9 (a planner's error of
    1e-13 mm is noise too), so that the CPU kernels' noise is not seen."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{round(value, 9) + 0.0:.9g}" if math.isfinite(value) else str(value)
    return str(value)


def digest(rows: list[dict[str, Any]]) -> str:
    """sha256 (hex) of the rows sorted by index, their non-provenance columns (`DIGESTED`)."""
    h = hashlib.sha256()
    for row in sorted((normalize(r) for r in rows), key=lambda r: r["index"]):
        h.update(("\x1f".join(_canonical(row[c]) for c in DIGESTED) + "\n").encode("utf-8"))
    return h.hexdigest()


def is_parquet(path: str | Path) -> bool:
    return Path(path).suffix.lower() == ".parquet"


def stream_path(out: str | Path) -> Path:
    """Where rows are streamed as they finish: the CSV itself, or `<out>.partial.csv` for parquet."""
    out = Path(out)
    return out.with_name(out.name + ".partial.csv") if is_parquet(out) else out


def _pyarrow() -> Any:
    try:
        pyarrow = importlib.import_module("pyarrow")
        importlib.import_module("pyarrow.parquet")
    except ImportError:
        raise InputError(PARQUET_NEEDS) from None
    return pyarrow


def _header(meta: dict[str, Any]) -> str:
    line = MAGIC + json.dumps(meta, sort_keys=True, separators=(",", ":"), default=str) + "\n"
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(COLUMNS)
    return line + buffer.getvalue()


def _write_csv(target: Path, meta: dict[str, Any], rows: list[dict[str, Any]]) -> None:
    with target.open("w", encoding="utf-8", newline="") as fh:
        fh.write(_header(meta))
        writer = csv.writer(fh, lineterminator="\n")
        for row in rows:
            writer.writerow([_text(row[c]) for c in COLUMNS])


class RowWriter:
    """Rows to `path` (.csv, or .parquet with pyarrow) as they finish; `finish` sorts them in place.

    `rows`: rows already done (a resumed sweep's); the streamed file is rewritten with them first.
    A row of an index already written replaces nothing: the first one stays.
    """

    def __init__(self, path: str | Path, meta: dict[str, Any], rows: Iterable[dict[str, Any]] = ()) -> None:
        self.path, self.meta = Path(path), dict(meta)
        if is_parquet(self.path):
            _pyarrow()
        elif self.path.suffix.lower() != ".csv":
            raise InputError("give a .csv or .parquet file name", arg="out", value=str(self.path))
        check_folder(self.path, "out")
        self.stream = stream_path(self.path)
        self.rows: dict[int, dict[str, Any]] = {}
        for row in rows:
            self.rows.setdefault(normalize(row)["index"], normalize(row))
        with StagedSet([self.stream]) as staged:  # the header (and resumed rows) land whole
            _write_csv(staged.temps[0], self.meta, list(self.rows.values()))
            staged.commit()
        self._fh = self.stream.open("a", encoding="utf-8", newline="")
        self._csv = csv.writer(self._fh, lineterminator="\n")

    def __enter__(self) -> RowWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    @property
    def done(self) -> set[int]:
        return set(self.rows)

    def write(self, row: dict[str, Any]) -> None:
        """Append one row and flush it to disk."""
        row = normalize(row)
        if row["index"] in self.rows:
            return
        self.rows[row["index"]] = row
        self._csv.writerow([_text(row[c]) for c in COLUMNS])
        self._fh.flush()

    def finish(self) -> dict[str, Any]:
        """Rewrite the table sorted by index (atomically); returns the final meta (with `digest`)."""
        self.close()
        rows = [self.rows[k] for k in sorted(self.rows)]
        meta = {**self.meta, "digest": digest(rows), "rows": len(rows)}
        with StagedSet([self.path]) as staged:
            if is_parquet(self.path):
                _write_parquet(staged.temps[0], meta, rows)
            else:
                _write_csv(staged.temps[0], meta, rows)
            staged.commit()
        if self.stream != self.path:
            self.stream.unlink(missing_ok=True)
        return meta


def _write_parquet(target: Path, meta: dict[str, Any], rows: list[dict[str, Any]]) -> None:
    pa = _pyarrow()
    arrays, fields = [], []
    for c in COLUMNS:
        values = [r[c] for r in rows]
        kind = (
            pa.int64() if c in INTS else pa.float64() if c in FLOATS else pa.bool_() if c in BOOLS else None
        )
        try:
            array = pa.array(values, type=kind or pa.string())
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # a cell kept as text
            array = pa.array([None if v is None else _text(v) for v in values], type=pa.string())
        arrays.append(array)
        fields.append(pa.field(c, array.type))
    schema = pa.schema(fields, metadata={"kr5sim_sweep": json.dumps(meta, sort_keys=True, default=str)})
    pa.parquet.write_table(pa.Table.from_arrays(arrays, schema=schema), target)


def read_rows(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(meta, rows) of a sweep's table (.csv, or .parquet); a CSV's last line cut short is dropped."""
    path = Path(path)
    if is_parquet(path):
        pa = _pyarrow()
        try:
            table = pa.parquet.read_table(path)
        except (OSError, pa.ArrowInvalid) as exc:
            raise InputError(f"cannot read {path}: {exc}; give a sweep's table") from None
        raw = (table.schema.metadata or {}).get(b"kr5sim_sweep")
        if raw is None:
            raise InputError(f"{path} is not a kr5sim sweep table (no kr5sim_sweep metadata)")
        return json.loads(raw), [normalize(r) for r in table.to_pylist()]
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {path}: {exc}") from None
    first, _, body = text.partition("\n")
    if not first.startswith(MAGIC):
        raise InputError(f"{path} is not a kr5sim sweep table (its first line is not '{MAGIC.strip()} ...')")
    if body and not body.endswith("\n"):
        body = body[: body.rfind("\n") + 1]  # a row cut short by a crash
    try:
        meta = json.loads(first[len(MAGIC) :])
    except json.JSONDecodeError:
        raise InputError(f"{path}: its first line's meta is not JSON; start a new file") from None
    reader = csv.DictReader(io.StringIO(body))
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise InputError(f"{path} has other columns than this kr5sim's sweep table; start a new file")
    return meta, [normalize(r) for r in reader]
