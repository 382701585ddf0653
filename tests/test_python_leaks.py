"""A long-running Python process that tries many bad scenes does not grow: hycloth.Cloth objects
refused at ClothSetFromOptions (the constructor destroys them), at ClothSetUp or at the output's
opening (destroyed by the `with` block) give back all PETSc allocated for them. petsc4py 3.18
exposes no PETSc memory counter, so the process reads PetscMallocGetCurrentUsage from the PETSc
library it loaded, through ctypes; -malloc_debug makes PETSc count every block (and list at
PetscFinalize any still allocated). Measured before this check: a rejected OBJ file kept 53 KB."""
import re
import subprocess
import sys

from hycloth import runs

SCRIPT = r'''
import ctypes, sys
import petsc4py
petsc4py.init(["-malloc_debug", "-malloc_dump"])
from petsc4py import PETSc
import hycloth

lib = ctypes.CDLL(next(line.split()[-1] for line in open("/proc/self/maps") if "libpetsc" in line))
lib.PetscMallocGetCurrentUsage.argtypes = [ctypes.POINTER(ctypes.c_double)]


def usage():
    PETSc.garbage_cleanup()
    value = ctypes.c_double()
    assert lib.PetscMallocGetCurrentUsage(ctypes.byref(value)) == 0
    return value.value


GRID = {"hc_nx": 8, "hc_ny": 8, "hc_steps": 5}
# (options, where they are refused: "options" in the constructor, "set_up", "run")
BAD = [({"hc_dt": -1}, "options"),
       ({"hc_effects": "gravity,magnetism"}, "options"),
       ({"hc_integrator": "leapfrog"}, "options"),
       (dict(GRID, hc_pin_indices=64, hc_output="none"), "set_up"),
       (dict(GRID, hc_pins="middle", hc_output="none"), "set_up"),
       ({"hc_mesh": sys.argv[1], "hc_output": "none"}, "set_up"),
       (dict(GRID, hc_restart=sys.argv[2], hc_output="none"), "set_up"),
       (dict(GRID, hc_effects="box", hc_box_min="1,1,1", hc_output="none"), "options"),
       (dict(GRID, hc_output=sys.argv[3]), "run")]


def refuse_all():
    for options, stage in BAD:
        try:
            with hycloth.Cloth(options=options) as cloth:
                if stage == "set_up":
                    cloth.set_up()
                elif stage == "run":
                    cloth.run()
        except hycloth.Error:
            continue
        raise SystemExit(f"not refused: {options}")


refuse_all()  # first use: PETSc's registries, log events and caches
before = usage()
for _ in range(10):
    refuse_all()
print(f"usage {before:.0f} {usage():.0f}")
'''


def test_refused_cloths_give_back_their_memory(tmp_path):
    mesh = tmp_path / "bad.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 4\n")  # 4 is past the 3 vertices
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(mesh), str(tmp_path / "missing.h5"), str(tmp_path / "no" / "dir" / "out.h5")],
                          cwd=tmp_path, env=runs.environment(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    before, after = map(float, re.search(r"^usage (\d+) (\d+)$", proc.stdout, re.M).groups())
    assert after == before, f"PETSc's allocated memory grew by {after - before:.0f} bytes over 90 refused cloths"
    # and at PetscFinalize (at exit), nothing the refused cloths allocated is left
    assert not re.search(r"^\[\s*\d+\]\s*\d+ bytes ", proc.stdout, re.M), proc.stdout
