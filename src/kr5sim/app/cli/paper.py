"""`kr5sim paper`: the paper's experiments, their report (Markdown, JSON, HTML) and four videos."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from kr5sim.app import paper, report
from kr5sim.app.cli import say
from kr5sim.app.progress import ProgressBar
from kr5sim.errors import InputError, RenderError
from kr5sim.files import check_folder
from kr5sim.viz import DEFAULT_SIZE, check_request


def cmd_paper(args: argparse.Namespace) -> str:
    if not args.out.strip():
        raise InputError("--out: give a folder name, e.g. renders/paper")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out}: exists and is not a folder")
    names = (
        report.REPORT_FILES
        if args.no_videos
        else (*report.REPORT_FILES, *paper.VIDEO_FILES, *paper.PLOT_FILES)
    )
    for name in names:  # before the experiments: every file of the set can be written
        check_folder(Path(args.out) / name, "out")
    if not args.no_videos:
        check_request(DEFAULT_SIZE)  # a GL backend that cannot work: say so before the experiments
    result = paper.run(repeats=args.repeats)
    if args.no_videos:
        written = report.write_report(result, args.out)
    else:
        try:
            with ProgressBar("rendering") as bar:
                written = report.publish(result, args.out, progress=bar, workers=args.jobs)
        except RenderError as exc:
            raise RenderError(
                f"{exc}; nothing in {args.out} was replaced: fix the rendering, or run kr5sim paper"
                " --no-videos"
            ) from None
    files = ", ".join(str(p) for p in written)
    if args.json:
        say(f"kr5sim paper: wrote {files}")
        return json.dumps(result.report, indent=2, allow_nan=False)
    return report.tables_text(result.report) + f"\n\nwrote {files}"
