"""The distributed choices, measured side by side in one run (a benchmark, not a test):
ghost forces redundant vs reverse scatter-add; a system over the implicit rows only vs every free
particle; one global KSP vs local subregion solves. Writes docs/distributed_bench.md."""
import argparse
import statistics
import sys
import tempfile
from pathlib import Path

import h5py
from hycloth import runs

REPO = Path(__file__).resolve().parent.parent
EVENTS = ["ClothForces", "ClothGhostExch", "ClothAssembly", "ClothSolve", "ClothStep"]


def run(work, name, ranks, args, repeats):
    """Median seconds per step (steps after the first) and the slowest rank's event times, best of `repeats`."""
    best = None
    for k in range(repeats):
        out, log = work / f"{name}{k}.h5", work / f"{name}{k}.py"
        result = runs.run(args, ranks, cwd=work, output=out, log_view=log, timeout=None, check=True)
        with h5py.File(out, "r") as f:
            s = f["stats"][:]
        row = {"s_per_step": statistics.median(s["wall_seconds"][1:]), "implicit": s["implicit_particles"].mean(),
               "subregions": s["subregions"].mean(), "crossing": s["crossing_subregions"].mean(), "its": s["ksp_iterations"][1:].mean()}
        for e in EVENTS:  # the stage "Cloth steps": every step but the first; the slowest rank
            row[e] = result.log_view.time(e, "Cloth steps")
        if best is None or row["s_per_step"] < best["s_per_step"]:
            best = row
    return best


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--grid", type=int, default=200, help="grid side (default 200)")
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--repeats", type=int, default=3, help="runs of each configuration; the fastest is kept")
    p.add_argument("--out", type=Path, default=REPO / "docs" / "distributed_bench.md")
    a = p.parse_args()
    n = a.grid
    # 1 cm spacing, 5 kg/m^2 at 0.6 ms: the hybrid keeps 1-2% of the particles implicit, in 10-20 subregions
    base = ["-hc_nx", str(n), "-hc_ny", str(n), "-hc_width", str(0.01 * (n - 1)), "-hc_height", str(0.01 * (n - 1)),
            "-hc_steps", str(a.steps), "-hc_output_every", str(a.steps), "-hc_dt", "6e-4", "-hc_density", "5"]
    cases = [
        ("Ghost forces (explicit integrator, 2 ranks)", "ClothForces", [
            ("redundant", 2, base + ["-hc_integrator", "explicit", "-hc_dt", "1e-4", "-hc_ghost_forces", "redundant"]),
            ("reverse scatter-add", 2, base + ["-hc_integrator", "explicit", "-hc_dt", "1e-4", "-hc_ghost_forces", "reverse"])]),
        ("Rows of the system (hybrid + SOR, 1 rank)", "ClothSolve", [
            ("implicit particles only", 1, base + ["-hc_integrator", "hybrid"]),
            ("every free particle", 1, base + ["-hc_integrator", "hybrid", "-hc_system_all_rows"])]),
        ("Rows of the system (hybrid + SOR, 2 ranks)", "ClothSolve", [
            ("implicit particles only", 2, base + ["-hc_integrator", "hybrid"]),
            ("every free particle", 2, base + ["-hc_integrator", "hybrid", "-hc_system_all_rows"])]),
        ("Subregion solve (hybrid + SOR, 2 ranks)", "ClothSolve", [
            ("global", 2, base + ["-hc_integrator", "hybrid", "-hc_subregion_solve", "global"]),
            ("local", 2, base + ["-hc_integrator", "hybrid", "-hc_subregion_solve", "local"])]),
        ("Subregion solve (hybrid + SOR, 4 ranks, oversubscribed)", "ClothSolve", [
            ("global", 4, base + ["-hc_integrator", "hybrid", "-hc_subregion_solve", "global"]),
            ("local", 4, base + ["-hc_integrator", "hybrid", "-hc_subregion_solve", "local"])]),
    ]
    lines = [f"# Distributed choices, measured\n\nMade by `scripts/distributed_bench{' ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else ''}` "
             f"on this machine (2 cores; 4 ranks are oversubscribed): do not edit by hand. A {n}x{n} hanging cloth, 1 cm spacing, "
             f"{a.steps} steps; each configuration run {a.repeats} times, the fastest kept. Seconds per step: median over the steps after "
             "the first. Event times: the slowest rank's, over every step but the first (the stage \"Cloth steps\").\n"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for title, key, variants in cases:
            rows = [(label, run(work, f"c{abs(hash((title, label)))}", ranks, args, a.repeats)) for label, ranks, args in variants]
            ref = rows[0][1]
            lines += [f"## {title}\n", f"| variant | s/step | vs first | {key} (s) | ghost exchange (s) | implicit particles | subregions (crossing) | KSP its |",
                      "|---|---|---|---|---|---|---|---|"]
            for label, r in rows:
                lines.append(f"| {label} | {r['s_per_step']:.5f} | {r['s_per_step'] / ref['s_per_step']:.2f} | {r[key]:.4f} | {r['ClothGhostExch']:.4f} | "
                             f"{r['implicit']:.0f} | {r['subregions']:.1f} ({r['crossing']:.1f}) | {r['its']:.1f} |")
            lines.append("")
            print(title, [(label, round(r["s_per_step"], 5)) for label, r in rows], flush=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
