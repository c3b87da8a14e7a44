"""Tools on the KR5's flange: the tool centre point (TCP) as a full transform, and a named library.

Frames. DH frame 6 sits at the wrist centre C (b6 = 0) with z along axis 6: it is the paper's
end-effector frame and the MJCF's `ee` site frame. KUKA's flange frame ($FLANGE, the TCP of the null
tool; ROS-Industrial's `tool0`) sits `FLANGE_OFFSET` further along axis 6 with z out of the flange: in
frame 6 it is Tz(0.115 m) Rz(180 deg), flange x = -frame-6 x, flange y = -frame-6 y, flange z = frame-6
z (models/README.md has the KUKA conventions and their sources). ROS's REP-199 `flange` link (x out of
the flange) is an attachment frame, not KUKA's: `ROS_FLANGE_IN_FRAME6`. A tool is given the KUKA way,
as the transform from the flange frame to the TCP (TOOL_DATA: TCP = FLANGE Trans(X, Y, Z) Rz(A) Ry(B)
Rx(C)), or as the paper's shorthand b6: the TCP b6 along axis 6 from C, with frame 6's axes.
`Tool.frame6` is the TCP in frame 6, what the kinematics use.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kr5sim.checks import one_line
from kr5sim.errors import InputError
from kr5sim.files import read_toml
from kr5sim.geometry.arrays import as_array, check_rotation
from kr5sim.geometry.kuka import abc_to_matrix
from kr5sim.kinematics.model import MAX_TOOL_OFFSET, check_tool_offset, models_dir

Array = NDArray[np.float64]

FLANGE_OFFSET = 0.115  # [m] the flange face beyond the wrist centre along axis 6
"""The flange face beyond the wrist centre along axis 6 [m]."""
# KUKA's flange frame in frame 6: Tz(FLANGE_OFFSET) Rz(180 deg), z out of the flange (columns: its x, y, z)
FLANGE_IN_FRAME6 = np.eye(4)
"""KUKA's flange frame in DH frame 6 (4, 4) [m]: Tz(FLANGE_OFFSET) Rz(180 deg), z out of the flange
(read-only)."""
FLANGE_IN_FRAME6[:3, :3] = np.diag([-1.0, -1.0, 1.0])
FLANGE_IN_FRAME6[2, 3] = FLANGE_OFFSET
FLANGE_IN_FRAME6.flags.writeable = False
# ROS REP-199's `flange` link in frame 6, x out of the flange (its x, y, z = frame-6 z, -y, x): KUKA's
# flange frame turned by Ry(-90 deg); ROS-Industrial's `tool0` is that link turned by Ry(+90 deg) back
ROS_FLANGE_IN_FRAME6 = np.eye(4)
"""ROS REP-199's `flange` link in DH frame 6 (4, 4) [m], x out of the flange: KUKA's flange frame turned by
Ry(-90 deg)."""
ROS_FLANGE_IN_FRAME6[:3, :3] = [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]
ROS_FLANGE_IN_FRAME6[2, 3] = FLANGE_OFFSET
ROS_FLANGE_IN_FRAME6.flags.writeable = False
LIBRARY = "tools.toml"  # in models/, beside kr5_arc.xml
MAX_TOOL_FILE_BYTES = 2**20  # [bytes] a tool file larger than this is refused
MAX_TOOL_DEPTH = 8  # tables and arrays nested deeper than this in a tool file are refused
TOOL_FORMS = "a Tool, b6 [m], a library name, a TOML file or a (4, 4) flange-to-TCP transform [m]"


@dataclass(frozen=True)
class Tool:
    """A tool: its name and its TCP.

    Attributes:
        name: the library name, or a description of how it was given.
        frame6: (4, 4) the TCP in DH frame 6 at the wrist centre [m] (read-only).
    """

    name: str
    frame6: Array

    @property
    def flange(self) -> Array:
        """(4, 4) the TCP in KUKA's flange frame, z out of the flange [m] (TOOL_DATA in SI)."""
        out: Array = _inverse(FLANGE_IN_FRAME6) @ self.frame6
        return out

    @property
    def lever(self) -> Array:
        """(3,) the TCP's position in frame 6 [m]."""
        return np.array(self.frame6[:3, 3])

    @property
    def rotation(self) -> Array:
        """(3, 3) the TCP's axes in frame 6."""
        return np.array(self.frame6[:3, :3])

    @property
    def axial(self) -> bool:
        """The TCP lies on axis 6 with frame 6's axes: the paper's b6 shorthand."""
        return bool(np.array_equal(self.frame6[:3, :3], np.eye(3)) and not self.frame6[:2, 3].any())

    def summary(self) -> dict[str, Any]:
        """JSON-ready: name, b6 [m] if axial, the TCP in frame 6 and in the flange frame (4 x 4 rows).

        Returns:
            {"name", "b6_m" [m] or None, "frame6", "flange"} (the transforms as (4, 4) lists [m]).
        """
        return {
            "name": self.name,
            "b6_m": float(self.frame6[2, 3]) if self.axial else None,
            "frame6": self.frame6.tolist(),
            "flange": self.flange.tolist(),
        }


def _inverse(t: Array) -> Array:
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


def _frozen(name: str, frame6: Array) -> Tool:
    frame6 = np.array(frame6, dtype=np.float64)
    frame6.flags.writeable = False
    return Tool(name, frame6)


def offset_tool(b6: float) -> Tool:
    """The paper's shorthand: the TCP b6 [m] along axis 6 from the wrist centre, frame 6's axes.

    Args:
        b6: the TCP's distance beyond the wrist centre along axis 6 [m]

    Raises:
        InputError: b6 negative, not finite or too long.
    """
    frame6 = np.eye(4)
    frame6[2, 3] = check_tool_offset(b6)
    return _frozen(f"b6 = {frame6[2, 3]:g} m", frame6)


def flange_tool(flange_to_tcp: ArrayLike, name: str = "custom") -> Tool:
    """A tool from its TCP in KUKA's flange frame (z out of the flange): a (4, 4) homogeneous
    transform [m].

    Args:
        flange_to_tcp: the TCP in KUKA's flange frame (4, 4) [m]
        name: the tool's name

    Raises:
        InputError: not one homogeneous (4, 4) rigid transform, or the TCP too far from the flange.
    """
    t = as_array(flange_to_tcp, (4, 4), "tool (flange-to-TCP transform)")
    if t.ndim != 2:
        raise InputError(f"a tool is one (4, 4) transform, got shape {t.shape}", arg="tool")
    check_rotation(t[:3, :3], "the tool's rotation part")
    if np.abs(t[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-9:
        raise InputError("the tool transform's last row must be [0, 0, 0, 1]", arg="tool")
    reach = float(np.linalg.norm(t[:3, 3]))
    if reach > MAX_TOOL_OFFSET:
        raise InputError(
            f"the TCP is {reach:.3g} m from the flange, at most {MAX_TOOL_OFFSET:g} m", arg="tool"
        )
    return _frozen(name, FLANGE_IN_FRAME6 @ t)


def kuka_tool(xyz_mm: ArrayLike, abc_deg: ArrayLike, name: str = "custom") -> Tool:
    """A tool from KUKA TOOL_DATA: X, Y, Z [mm] and A, B, C [deg] in KUKA's flange frame (z out of the
    flange), TCP = FLANGE Trans(X, Y, Z) Rz(A) Ry(B) Rx(C).

    Args:
        xyz_mm: X, Y, Z (3,) [mm]
        abc_deg: A, B, C (3,) [deg]
        name: the tool's name
    """
    xyz = as_array(xyz_mm, (3,), "tool X, Y, Z [mm]")
    abc = as_array(abc_deg, (3,), "tool A, B, C [deg]")
    if xyz.ndim != 1 or abc.ndim != 1:
        raise InputError("a tool has one X, Y, Z and one A, B, C", arg="tool")
    t = np.eye(4)
    t[:3, :3] = abc_to_matrix(abc)
    t[:3, 3] = xyz / 1000.0
    return flange_tool(t, name)


def tool_names() -> list[str]:
    """The named tools of the library (models/tools.toml)."""
    return list(_library())


def get_tool(
    tool: Tool | str | os.PathLike[str] | float | ArrayLike | None = None, tool_offset: float = 0.0
) -> Tool:
    """A `Tool` from what users give (the rule in `kr5sim`'s docstring): a Tool; b6 [m], the paper's
    shorthand, as a number or its text ("0.115"); a library name (`tool_names`); a TOML file of one
    tool (a name ending in .toml, an existing file, or any os.PathLike); a (4, 4) flange-to-TCP
    transform [m]. None: the b6 shorthand `tool_offset` [m].

    Args:
        tool: a `Tool`, b6 [m], a library name, a TOML file or a (4, 4) flange-to-TCP transform [m];
            None: `tool_offset`
        tool_offset: b6 [m] when `tool` is None

    Raises:
        InputError: none of these forms, or both `tool` and a non-zero `tool_offset`.
    """
    if tool is None:
        return offset_tool(tool_offset)
    if float(tool_offset) != 0.0:
        raise InputError("give a tool or a tool offset b6, not both", arg="tool_offset")
    if isinstance(tool, Tool):
        return tool
    if isinstance(tool, Real) and not isinstance(tool, bool):
        return offset_tool(float(tool))
    if isinstance(tool, os.PathLike):
        return _file_to_tool(Path(tool))
    if isinstance(tool, str):
        return _named_tool(tool)
    if isinstance(tool, bool) or _shape(tool) != (4, 4):
        raise InputError(f"must be {TOOL_FORMS}, got {one_line(repr(tool), 60)}", arg="tool")
    return flange_tool(tool)


def _named_tool(name: str) -> Tool:
    """The tool a text names: b6 [m] as text, a library name, else a TOML file."""
    try:
        return offset_tool(float(name))  # "0.115": the b6 shorthand, as a task file may give it
    except ValueError:
        pass
    library = _library()
    if name in library:
        return _table_to_tool(name, library[name], LIBRARY)
    if name.endswith(".toml") or Path(name).is_file():
        return _file_to_tool(Path(name))
    raise InputError(
        f"unknown tool {name!r}: give a name ({', '.join(library)}), a .toml file, b6 [m] or a 4 x 4"
        " transform",
        arg="tool",
    )


def _shape(value: Any) -> tuple[int, ...] | None:
    """`value`'s array shape (None: ragged, not an array)."""
    try:
        return tuple(np.shape(value))
    except ValueError:
        return None


def _library() -> dict[str, dict[str, Any]]:
    return dict(read_toml(models_dir() / LIBRARY, "the tool library")["tool"])


def _file_to_tool(path: Path) -> Tool:
    """One tool from a TOML file: a [tool] table with the library's keys."""
    doc = _read_tool_file(path)
    table = doc.get("tool")
    if not isinstance(table, dict):
        raise InputError(f"the tool file {path} needs a [tool] table (see models/{LIBRARY})", arg="tool")
    return _table_to_tool(str(table.get("name", path.stem)), table, str(path))


def _read_tool_file(path: Path) -> dict[str, Any]:
    """The TOML of a tool file (`kr5sim.files.read_toml`: a regular file of at most
    `MAX_TOOL_FILE_BYTES`, nested at most `MAX_TOOL_DEPTH` deep)."""
    return read_toml(path, "the tool file", MAX_TOOL_FILE_BYTES, MAX_TOOL_DEPTH, arg="tool")


def _table_to_tool(name: str, table: dict[str, Any], where: str) -> Tool:
    """A tool from a TOML table: `b6_m` (the shorthand), or `xyz_mm` and `abc_deg` (TOOL_DATA)."""
    known = {"name", "description", "b6_m", "xyz_mm", "abc_deg"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise InputError(
            f"{where}: tool {name!r} has an unknown key {unknown[0]!r} (keys: {', '.join(sorted(known))})"
        )
    if "b6_m" in table:
        if "xyz_mm" in table or "abc_deg" in table:
            raise InputError(f"{where}: tool {name!r} gives b6_m and xyz_mm/abc_deg: give one")
        tool = offset_tool(table["b6_m"])
    else:
        tool = kuka_tool(table.get("xyz_mm", [0.0, 0.0, 0.0]), table.get("abc_deg", [0.0, 0.0, 0.0]))
    return _frozen(name, tool.frame6)
