"""The shape of `kr5sim paper`'s report (report.json, `kr5sim paper --json`), as TypedDicts so that mypy
checks the keys. Errors in mm, times in s."""

from __future__ import annotations

from typing import Any, TypedDict


class RunErrors(TypedDict):
    """One eq. 14 run of Table 3."""

    error_final_mm: float
    error_max_mm: float
    time_s: float


class Table3Row(TypedDict):
    steps: int
    line: RunErrors
    circle: RunErrors


class Table4Row(TypedDict):
    criterion: str
    line_s: float
    circle_s: float


class BeyondRun(TypedDict):
    """clik or pinv on one path, 100 steps."""

    error_final_mm: float
    error_max_mm: float
    ori_err_max_deg: float
    time_s: float


class Setup(TypedDict):
    tool_offset_m: float
    jacobian_start_branch: dict[str, str]
    line_100_error_mm_by_start_branch: dict[str, float]
    line_length_m: float
    circle_length_m: float
    repeats: int
    timing: str
    machine: str
    python: str
    numpy: str


class _VideoFile(TypedDict):
    file: str
    pos_err_max_mm: float
    pos_err_rms_mm: float


class Video(_VideoFile, total=False):
    plot: str  # the run's plot (`kr5sim.plot_run`), beside the video


class _Report(TypedDict):
    table3: list[Table3Row]
    table4: list[Table4Row]
    analytic_error_mm: dict[str, float]
    beyond_paper: dict[str, BeyondRun]
    paper: dict[str, Any]  # the paper's own Tables 3 and 4, in the same shapes
    setup: Setup


class PaperReport(_Report, total=False):
    """The whole report; `videos` ("<path>_<planner>" -> video) once they are rendered."""

    videos: dict[str, Video]
