"""KRL, KUKA's robot language, in and out of kr5sim: `load` reads a program (.src with its .dat, and
a $config.dat) into kr5sim's task, a `Program` with its `CartesianPath`, tool and load; `export`
writes a path as a .src + .dat a KR C4 loads.

The subset (a lark grammar, krl.lark) and what is approximated are in docs/guide/krl.md;
anything outside it is refused with an InputError naming the file, line, column and statement.
Run a program with `kr5sim.run(kr5sim.RunConfig(**program.run_fields()))` (its path, tool and start;
the load comes with the path) or `kr5sim krl run PROG.src`.
"""

from kr5sim.krl.program import Program, configuration, load
from kr5sim.krl.writer import export, export_text

__all__ = ["Program", "configuration", "export", "export_text", "load"]
