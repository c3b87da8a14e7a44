"""examples/tour.ipynb runs top to bottom in a fresh kernel (nbclient): no cell raises, the video and
the plots are shown inline, and its printed numbers are the API's."""

from __future__ import annotations

import base64
import os
import re
import sys
from pathlib import Path
from typing import Any

import pytest

import kr5sim
from kr5sim.planning import paper_line

nbclient = pytest.importorskip("nbclient")  # not in the oldest-versions suite
nbformat = pytest.importorskip("nbformat")
pytest.importorskip("ipykernel")  # the kernel the tour runs in

TOUR = Path(__file__).resolve().parents[1] / "examples" / "tour.ipynb"
CELL_TIMEOUT_S = 180  # per cell; each takes about a second here, more under load
WHERE = "import sys, kr5sim\nprint(sys.executable)\nprint(kr5sim.__file__)"  # appended: which kr5sim ran


def kernel_env() -> dict[str, str]:
    """The test's environment for the kernel: this kr5sim's source first on PYTHONPATH (unless it is
    installed in site-packages, which the kernel finds anyway), no display."""
    env = dict(os.environ)
    src = Path(kr5sim.__file__).resolve().parents[1]
    if src.name != "site-packages":
        rest = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != str(src)]
        env["PYTHONPATH"] = os.pathsep.join([str(src), *rest])
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):  # the tour renders off-screen
        env.pop(name, None)
    return env


def outputs(nb: Any, marker: str) -> list[Any]:
    """The outputs of the one code cell whose source holds `marker`."""
    cells = [c for c in nb.cells if c.cell_type == "code" and marker in c.source]
    assert len(cells) == 1, f"{len(cells)} code cells hold {marker!r}"
    return list(cells[0].outputs)


def printed(nb: Any, stream: str = "stdout") -> str:
    """Everything the notebook's cells printed to `stream`."""
    return "".join(
        o.text for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.get("name") == stream
    )


def number(pattern: str, text: str) -> float:
    """The number the regular expression's group matches in `text`."""
    found = re.search(pattern, text)
    assert found, f"{pattern!r} not in the printed text:\n{text}"
    return float(found[1])


@pytest.fixture(scope="module")
def executed(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The tour executed in a temporary working directory, with one cell appended that says which
    Python and which kr5sim the kernel used."""
    assert kr5sim.__file__ is not None
    nb = nbformat.read(TOUR, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(WHERE))
    where = tmp_path_factory.mktemp("tour")
    client = nbclient.NotebookClient(
        nb, timeout=CELL_TIMEOUT_S, kernel_name="python3", resources={"metadata": {"path": str(where)}}
    )
    client.execute(env=kernel_env())  # a cell that raises stops it with a CellExecutionError
    return nb


def test_committed_without_outputs() -> None:
    """The notebook is committed cleared: no outputs and no execution counts."""
    nb = nbformat.read(TOUR, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


def test_runs_this_kr5sim_off_screen(executed: Any) -> None:
    """The kernel ran this Python and this kr5sim, with an off-screen GL backend and without errors."""
    lines = outputs(executed, WHERE)[0].text.splitlines()
    assert lines == [sys.executable, kr5sim.__file__]
    assert re.search(r"MUJOCO_GL = (egl|osmesa)\n", printed(executed))
    errors = [
        o for c in executed.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"
    ]
    assert errors == []
    assert "Kr5simWarning" not in printed(executed, "stderr")


def test_video_and_plots_inline(executed: Any) -> None:
    """The video cell shows an inline base64 MP4 in a <video>, and both plot cells a PNG."""
    html = "".join(
        o.data.get("text/html", "") for o in outputs(executed, "mediapy.show_video") if "data" in o
    )
    assert "<video" in html
    encoded = re.search(r'src="data:video/mp4;base64,([A-Za-z0-9+/=]+)"', html)
    assert encoded, html[:300]
    assert base64.b64decode(encoded[1])[4:8] == b"ftyp"  # an MP4's first box
    for marker in ("ax.plot(log.t", "ax.plot(run_log.t"):
        pngs = [o.data["image/png"] for o in outputs(executed, marker) if "image/png" in o.get("data", {})]
        assert len(pngs) == 1, marker
        assert base64.b64decode(pngs[0]).startswith(b"\x89PNG")


def test_printed_numbers_are_the_apis(executed: Any) -> None:
    """eq. 14's error on the paper's line at 100 steps and the 50 Hz run's tracking error, as printed,
    are those the API gives here."""
    text = printed(executed)
    samples = kr5sim.sample(paper_line(), steps=100)
    eq14 = kr5sim.plan(kr5sim.KR5(), samples, "jacobian").summary()["pos_err_max_mm"]
    run = kr5sim.run("line", rate=50).summary["pos_err_max_mm"]
    assert number(r"eq\. 14 \(jacobian\): max position error ([0-9.e+-]+) mm", text) == pytest.approx(
        eq14, rel=1e-3
    )
    assert number(r"tracking error: max ([0-9.e+-]+) mm", text) == pytest.approx(run, rel=1e-3)
    assert 4 < eq14 < 6  # the docs' 4.93 mm (the paper's 6.49 mm)
