"""`make validation`: regenerate every validation table and picture at full resolution.

Runs, in order (each script writes its own markdown page and pictures):
  docs/validation_tension.py   PD vs FEM and closed forms, open-hole tension, damage runs
  docs/anisotropy_table.py     stiffness errors at any angle, study vs calibrated constants
  docs/validation_cutting.py   the study's cutting findings, eight-angle tables, grid study
  docs/quasistatic_cutting.py  quasi-static cutting at the study's grid spacing
  docs/roundoff_cutting.py     round-off sensitivity of the study's cutting setting
  docs/validation_failure.py   fracture energy of the cohesive law, open-hole tension with failure
  docs/sensitivity_cutting.py  the cutting force when each fracture energy is halved or doubled
  docs/cutting_terms.py        what rake-face friction and the edge radius add to the force
  docs/workpiece_size.py       the cutting force in workpieces of 2, 4, 8 (16) mm height
  docs/tool_increment.py       how the tool increment samples the lattice-periodic cutting force
  docs/increment_overrun.py    why a tool increment may not exceed the contact radius
  docs/validation_laminate.py  laminates against CLT and FEM, free edge, failure, cutting a laminate
and docs/validation.md indexes them.  Pass --quick to smoke-test the
scripts on small grids.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
SCRIPTS = ["validation_tension.py", "anisotropy_table.py", "validation_cutting.py", "quasistatic_cutting.py", "roundoff_cutting.py",
           "validation_failure.py", "sensitivity_cutting.py", "cutting_terms.py", "workpiece_size.py", "tool_increment.py",
           "increment_overrun.py", "validation_laminate.py"]


def main() -> int:
    extra = sys.argv[1:]
    for s in SCRIPTS:
        print(f"== {s}", flush=True)
        args = [sys.executable, str(DOCS / s)] + (extra if s == "validation_cutting.py" else [])
        r = subprocess.run(args)
        if r.returncode != 0:
            print(f"{s} failed with exit status {r.returncode}", file=sys.stderr)
            return r.returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
