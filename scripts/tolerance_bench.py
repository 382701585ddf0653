"""Benchmark, not a test (issue 14, item 2): how far the trajectory of each KSP tolerance ends from
the exactly solved one (a sparse factorisation of the same step's system, same h), as a share of
the cloth's size (its rest extent), after 2 s: on the stiff drape under the policy's iterative
stiff solver (CG + ML, -hc_solver_direct_max 0; at these sizes the policy itself factors, which no
tolerance touches) and on the paper's scenes at their own steps under the policy (SOR there). The
default tolerance is the loosest whose every trajectory stays within 1% of the cloth's size.
Writes docs/tolerance.md.
    scripts/tolerance_bench [--quick]"""
import argparse
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

REPO = Path(__file__).resolve().parents[1]
RTOLS = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8]
# the policy's exact step: a Cholesky factorisation
EXACT = ["-hc_solver", "stiff", "-hc_solver_direct_max", 10 ** 9]
# the same exact step by another factorisation (PETSc's own): how far two exact trajectories of the
# scene drift apart from round-off alone (a chaotic scene magnifies any difference)
FLOOR = EXACT + ["-hc_stiff_pc_factor_mat_solver_type", "petsc", "-hc_stiff_pc_factor_mat_ordering_type", "nd"]
# (name, scene file, steps: 2 s, the scene's own options, the options that choose the solver under test)
STIFF_ML = ["-hc_solver", "stiff", "-hc_solver_direct_max", 0]
CASES = [
    ("stiff drape N = 32, CG + ML", "stiff_drape", 60, ["-hc_nx", 32, "-hc_ny", 32], STIFF_ML),
    ("stiff drape N = 64, CG + ML", "stiff_drape", 60, ["-hc_nx", 64, "-hc_ny", 64], STIFF_ML),
    ("stiff drape N = 128, CG + ML, 20 steps (2/3 s)", "stiff_drape", 20, ["-hc_nx", 128, "-hc_ny", 128], STIFF_ML),
    ("paper's drape 25x9, policy (SOR)", "drape_25x9", 2000, [], []),
    ("paper's drape 32x32, policy (SOR)", "drape_32x32", 2000, [], []),
    ("flag, policy (SOR)", "flag", 2000, [], []),
]


def run(work, scene, steps, options):
    out = work / "run.h5"
    runs.run_scene(scene, steps, out, options)
    with h5py.File(out) as f:
        stats = f["stats"][:]
        x = np.array(f["steps"][f"{steps:06d}"]["position"])
        rest = np.array(f["mesh/rest_position"])
    size = (rest.max(axis=0) - rest.min(axis=0)).max()
    return x, size, stats["ksp_iterations"].mean(), 1 / stats["wall_seconds"][1:].mean()


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the first case, 6 steps, two tolerances: checks the script runs")
    args = p.parse_args()
    cases = [(CASES[0][0], CASES[0][1], 6, CASES[0][3], CASES[0][4])] if args.quick else CASES
    rtols = RTOLS[:2] if args.quick else RTOLS
    rows, worst, chaotic = [], {r: 0.0 for r in rtols}, []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, scene, steps, own, solver in cases:
            exact, size, _, _ = run(work, scene, steps, own + EXACT)
            floor = np.abs(run(work, scene, steps, own + FLOOR)[0] - exact).max() / size
            rows.append((name, "exact, by PETSc's factorisation", f"{100 * floor:.3g}%", "1", ""))
            print(" | ".join(rows[-1]), flush=True)
            shares = {}
            for rtol in rtols:
                x, _, its, rate = run(work, scene, steps, own + solver + ["-ksp_rtol", rtol, "-hc_stiff_ksp_rtol", rtol])
                shares[rtol] = np.abs(x - exact).max() / size
                rows.append((name, f"{rtol:g}", f"{100 * shares[rtol]:.3g}%", f"{its:.1f}", f"{rate:.3g}"))
                print(" | ".join(rows[-1]), flush=True)
            # chaotic: even the tightest tolerance's difference from the exact step grows past 1%
            if shares[min(rtols)] > 0.01:
                chaotic.append(name)
            else:
                for rtol in rtols:
                    worst[rtol] = max(worst[rtol], shares[rtol])
    within = [r for r in rtols if worst[r] <= 0.01]
    loosest = max(within) if within else None
    table = ("| case | -ksp_rtol | distance from the exact solve / cloth size, after 2 s | KSP its / step | steps / s |\n|---|---|---|---|---|\n"
             + "".join("| " + " | ".join(row) + " |\n" for row in rows))
    verdict = (f"The loosest tolerance within 1% of the cloth's size in every case but the chaotic ones: **{loosest:g}** "
               f"(its worst case {100 * worst[loosest]:.3g}%)." if loosest else "No tolerance stays within 1% in every case.")
    if chaotic:
        verdict += (" Chaotic, left out: " + ", ".join(chaotic) + " (even at the tightest tolerance the trajectory ends more than 1% from"
                    " the exact one, while two exact factorisations agree: any difference in a step grows, a tolerance cannot bound it).")
    print(verdict)
    if not args.quick:
        (REPO / "docs" / "tolerance.md").write_text(
            "# What the KSP tolerance costs in accuracy\n\n"
            "Made by `scripts/tolerance_bench` (a benchmark, not a test). Each case runs 2 s of simulated time (N = 128: 2/3 s) at each\n"
            "`-ksp_rtol` (the stiff KSP's too) and is compared with the same run solved exactly at every step (a sparse\n"
            "factorisation, same h and split: Cholesky by CHOLMOD): the largest difference of a coordinate at the end, as a share of the\n"
            "cloth's size (the largest extent of its rest shape). One rank. The stiff drape is solved by the policy's\n"
            "iterative stiff solver (CG + ML), which it uses above `-hc_solver_direct_max` rows; at these sizes the policy\n"
            "factors, and no tolerance applies. The paper's scenes run under the policy, which keeps SOR there. Each case's\n"
            "first row is the exact step by another factorisation (PETSc's own): the distance round-off alone\n"
            "makes. A case whose tightest tolerance already ends more than 1% away is chaotic and left out of the verdict.\n\n"
            + table + "\n" + verdict + "\n")
        print("Wrote docs/tolerance.md")


if __name__ == "__main__":
    main()
