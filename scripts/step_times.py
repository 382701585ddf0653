"""Benchmark, not a test: median wall time per step of each integrator on the default hanging
cloth at a few sizes (explicit and rk4 at a smaller, stable step), measured side by side in one
run, from the /stats table of each run.
    scripts/step_times [ranks] [sizes...]      (default: 1 rank, 32 and 100)"""
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

INTEGRATORS = ("explicit", "rk4", "implicit", "hybrid")


def main(argv):
    ranks = argv[0] if argv else "1"
    sizes = argv[1:] or ["32", "100"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for n in sizes:
            for integ in INTEGRATORS:
                # explicit methods at a step they survive (the cost of a step does not depend on it)
                dt = "2e-5" if integ in ("explicit", "rk4") else "1e-3"
                runs.run(["-hc_nx", n, "-hc_ny", n, "-hc_steps", 200, "-hc_integrator", integ, "-hc_dt", dt,
                          "-hc_output", work / f"{integ}-{n}.h5", "-hc_output_every", 200, "-hc_ksp_fail", "warn"],
                         ranks, timeout=None, check=True)
        print(f"median wall ms per step over 200 steps, {ranks} rank(s); -hc_dt 1e-3 for implicit and hybrid, 2e-5 for explicit and rk4")
        print(f"{'grid':>9} {'integrator':>10} {'ms/step':>9} {'vs explicit':>12} {'implicit %':>10} {'KSP its':>8}")
        for n in sizes:
            base = None
            for integ in INTEGRATORS:
                with h5py.File(work / f"{integ}-{n}.h5") as f:
                    s = f["stats"][:]
                    free = f.attrs["particles"] - len(f["mesh/pinned"])
                ms = 1e3 * np.median(s["wall_seconds"])
                base = base or ms
                print(f"{n + 'x' + n:>9} {integ:>10} {ms:9.3f} {ms / base:12.2f} {100 * s['implicit_particles'].mean() / free:10.1f} {s['ksp_iterations'].mean():8.1f}")


if __name__ == "__main__":
    main(sys.argv[1:])
