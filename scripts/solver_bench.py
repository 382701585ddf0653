"""Benchmark, not a test (issue 14): the stiff drape (meshes/stiff_drape.yaml) under the solvers
the binary accepts today, side by side in one run: simulated seconds per wall second (h over the
mean wall time of a step, the first step left out: it builds the matrix and the solver), steps per
second, KSP iterations per step, the final largest structural strain, and how far the final
positions are from those of the run solved exactly (a direct Cholesky solve, same h), as a
fraction of the cloth's size (1 m). Writes docs/solver.md and its plot, docs/solver.png.
    scripts/solver_bench [--sizes 32,64,128] [--steps-of N:STEPS,...] [--ranks 1,2] [--quick]
The targets of issue 14 (defaults, h = 1/30, 2 ranks): 11, 2.4, 0.65, 0.2 simulated s per wall s
at N = 32, 64, 128, 256, within 1% of the cloth's size of the direct-solve trajectory."""
import argparse
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

REPO = Path(__file__).resolve().parents[1]
SCENE = ["-options_file_yaml", str(REPO / "meshes" / "stiff_drape.yaml")]
TARGETS = {32: 11, 64: 2.4, 128: 0.65, 256: 0.2}
# (name, options): what a user can give today; "direct" is the reference the others are measured against
SOLVERS = [
    ("default", []),  # the policy, -hc_solver auto
    ("sor+fallback", ["-hc_solver", "ksp"]),  # the hybrid's default before the policy: Richardson + SOR, CG fallback
    ("cg+jacobi", ["-ksp_type", "cg", "-pc_type", "jacobi", "-ksp_max_it", 10000]),
    ("cg+ml", ["-ksp_type", "cg", "-pc_type", "ml", "-ksp_max_it", 10000]),
    ("cg+gamg", ["-ksp_type", "cg", "-pc_type", "gamg", "-ksp_max_it", 10000]),
    ("cg+hcmcsor", ["-ksp_type", "cg", "-pc_type", "hcmcsor", "-pc_hcmcsor_symmetric", "-ksp_max_it", 10000]),
    ("direct", None),  # Cholesky: CHOLMOD on one rank, MUMPS across ranks
]
# above this size only the policy, CG + ML and the reference run: the others take tens of seconds a step
LARGE = 128
LARGE_SOLVERS = ("default", "cg+ml", "direct")
CHOICES = ("ksp", "stiff", "stagnated", "remembered", "asked")  # the stats column solver (hycloth.h, ClothSolverChoice)
# the paper's scenes at their own steps: the policy against the solve before it (-hc_solver ksp)
PAPER = [("drape_25x9", 1000), ("drape_32x32", 300), ("flag", 300)]


def direct(ranks):
    return ["-ksp_type", "preonly", "-pc_type", "cholesky", "-pc_factor_mat_solver_type", "cholmod" if ranks == 1 else "mumps",
            "-hc_initial_guess", "zero"]


def run(work, n, h, steps, ranks, options):
    out = work / "run.h5"
    out.unlink(missing_ok=True)
    args = SCENE + ["-hc_nx", n, "-hc_ny", n, "-hc_dt", repr(h), "-hc_steps", steps, "-hc_output", out,
                    "-hc_output_every", steps, "-hc_progress", "false", "-hc_ksp_fail", "warn"] + options
    result = runs.run(args, ranks, timeout=None)
    if not result.ok:
        return {"failed": result.error_line}
    with h5py.File(out) as f:
        stats = f["stats"][:]
        x = f["steps"][f"{steps:06d}"]["position"][()]
        springs, family, rest = f["mesh/springs"][()], f["mesh/spring_family"][()], f["mesh/rest_position"][()]
    structural = springs[family == 0]
    length = np.linalg.norm(x[structural[:, 0]] - x[structural[:, 1]], axis=1)
    rest_length = np.linalg.norm(rest[structural[:, 0]] - rest[structural[:, 1]], axis=1)
    wall = stats["wall_seconds"][1:].mean()
    return {"rate": h / wall, "steps_per_s": 1 / wall, "its": stats["ksp_iterations"].mean(), "fallbacks": int(stats["ksp_fallbacks"].sum()),
            "strain": (length / rest_length).max(), "x": x, "choice": choices(stats)}


def paper_scene(work, name, steps, options):
    """steps per second of a paper's scene at its own step"""
    out = work / "paper.h5"
    runs.run_scene(name, steps, out, options)
    with h5py.File(out) as f:
        stats = f["stats"][:]
    return 1 / stats["wall_seconds"][1:].mean(), stats["ksp_iterations"].mean(), choices(stats)


def choices(stats):
    """the steps of a run counted by the KSP that solved them (the stats column solver)"""
    codes, counts = np.unique(stats["solver"], return_counts=True)
    return ", ".join(f"{CHOICES[c]} {k}" for c, k in zip(codes, counts))


def plot(rows, path):
    """Simulated seconds per wall second against N, one line per solver and panel per (h, ranks),
    with the issue's targets (h = 1/30, 2 ranks)"""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    measured = [r for r in rows if len(r) > 5]
    panels = sorted({(r[1], r[2]) for r in measured}, key=lambda k: (-k[0], k[1]))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 4.2), squeeze=False, sharey=True)
    for ax, (h, ranks) in zip(axes[0], panels):
        for name, _ in SOLVERS:
            sel = sorted((r for r in measured if r[1] == h and r[2] == ranks and r[3] == name), key=lambda r: r[0])
            if sel:
                ax.plot([r[0] for r in sel], [float(r[4]) for r in sel], "o-", label=name)
        if (h, ranks) == (1 / 30, 2):
            ax.plot(list(TARGETS), list(TARGETS.values()), "k*", markersize=11, label="target")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("N (N x N particles)")
        ax.set_title(f"h = 1/{round(1 / h)}, {ranks} rank{'s' if ranks > 1 else ''}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("simulated s per wall s")
    axes[0][-1].legend(fontsize=7)
    fig.suptitle("The stiff drape: solvers side by side (scripts/solver_bench)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="32,64,128")
    p.add_argument("--ranks", default="1,2")
    p.add_argument("--steps-of", default="32:60,64:30,128:10,256:4", help="steps per size (N:STEPS): 60 steps of 1/30 s are the issue's 2 s")
    p.add_argument("--quick", action="store_true", help="N = 16 and 8 steps only: checks the script runs")
    args = p.parse_args()
    sizes = [16] if args.quick else [int(s) for s in args.sizes.split(",")]
    steps_of = {int(a): int(b) for a, b in (item.split(":") for item in args.steps_of.split(","))}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for n in sizes:
            steps = 8 if args.quick else steps_of.get(n, 10)
            # from N = 128 on, the targets' column only: h = 1/30 at 2 ranks
            for h in (1 / 30, 1 / 60) if n < LARGE else (1 / 30,):
                for ranks in (int(r) for r in args.ranks.split(",")) if n < LARGE else (2,):
                    solvers = [(name, opts) for name, opts in SOLVERS if n < LARGE or name in LARGE_SOLVERS]
                    measured = {name: run(work, n, h, steps * (1 if h > 0.02 else 2), ranks, opts if opts is not None else direct(ranks))
                                for name, opts in solvers}
                    ref = measured["direct"].get("x")
                    for name, _ in solvers:
                        m = measured[name]
                        if "failed" in m:
                            row = (n, h, ranks, name, "failed: " + m["failed"][:80])
                        else:
                            dist = np.abs(m["x"] - ref).max() if ref is not None else float("nan")
                            row = (n, h, ranks, name, f"{m['rate']:.3g}", f"{m['steps_per_s']:.3g}", f"{m['its']:.0f}", str(m["fallbacks"]),
                                   m["choice"], f"{m['strain']:.3f}", f"{dist:.1e}")
                        rows.append(row)
                        print(" | ".join(str(c) if not isinstance(c, float) else f"1/{round(1 / c)}" for c in row), flush=True)
        paper = []
        for name, steps in [] if args.quick else PAPER:
            now, before = paper_scene(work, name, steps, []), paper_scene(work, name, steps, ["-hc_solver", "ksp"])
            paper.append((name, str(steps), f"{now[0]:.4g}", f"{before[0]:.4g}", f"{now[0] / before[0]:.3f}", f"{now[1]:.1f}", f"{before[1]:.1f}", now[2]))
            print(" | ".join(paper[-1]), flush=True)
        if args.quick:  # the plot is drawn, not kept
            plot(rows, work / "solver.png")
    header = ("| N | h | ranks | solver | sim s / wall s | steps / s | KSP its / step | fallbacks | choice (steps) | max strain | distance from direct (m) |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n")
    paper_table = ("| scene | steps | steps / s, default | steps / s, -hc_solver ksp | ratio | KSP its / step, default | before | choice (steps) |\n"
                   "|---|---|---|---|---|---|---|---|\n" + "".join("| " + " | ".join(str(c) for c in row) + " |\n" for row in paper))
    table = "".join("| " + " | ".join(str(c) if not isinstance(c, float) else f"1/{round(1 / c)}" for c in row) + " |\n" for row in rows)
    doc = REPO / "docs" / "solver.md"
    if not args.quick:
        doc.write_text(
            "# Solvers on the stiff drape\n\n"
            "Made by `scripts/solver_bench` (a benchmark, not a test; timings on this 2-core machine, noisy: compare within a row\n"
            "group, measured one after the other in one run). The scene is `meshes/stiff_drape.yaml` (issue 14): N x N particles,\n"
            "1 m square, 0.2 kg/m^2, ks = kc = 1000, kshear = 500, kbend = 0.01, no damping, pinned at two corners, falling flat\n"
            "under gravity; every particle is implicit. Steps of 1/30 s: " + ", ".join(f"{b} at N = {a}" for a, b in steps_of.items())
            + " (60 are the issue's 2 s), twice as many of 1/60 s; from N = 128 on only h = 1/30 at 2 ranks, and only the policy,\n"
            "CG + ML and the reference. `default` is the policy (`-hc_solver auto`, docs/options.md); `sor+fallback` is the\n"
            "hybrid's default before it (`-hc_solver ksp`: Richardson + SOR, CG fallback); `direct` (CHOLMOD on one rank, MUMPS\n"
            "on two) is the exactly solved step the distance is measured from (the largest difference of a coordinate at the last\n"
            "step). KSP rtol is each solver's default (1e-6 here). `choice` counts the steps by the stats column `solver`.\n\n"
            "Issue 14's targets, defaults, h = 1/30, 2 ranks, simulated s per wall s: "
            + ", ".join(f"{v} at N = {k}" for k, v in TARGETS.items()) + ".\n\n![simulated s per wall s against N](solver.png)\n\n" + header + table
            + "\n## The paper's scenes at their own steps\n\nOne rank; the first step left out. The default must be no slower than"
            " the solve before the policy (ratio >= 1 but for noise).\n\n" + paper_table)
        plot(rows, doc.with_suffix(".png"))
        print(f"Wrote {doc} and {doc.with_suffix('.png')}")


if __name__ == "__main__":
    main()
