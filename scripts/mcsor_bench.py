"""Benchmark, not a test: PETSc's SOR (-pc_type sor: across ranks it is block Jacobi with SOR inside
each rank) against -pc_type hcmcsor (src/system/mcsor.c: multicolour block SOR, Gauss-Seidel across
ranks), both under Richardson to a tolerance, at 1, 2 and 4 ranks, on the paper's scene
(meshes/hanging.yaml, h = 1e-3, and the same at h = 4e-3 where the system couples further) and on
the stiff drape (meshes/stiff_drape.yaml, h = 1/30, N = 32 and 64, where Richardson + SOR may not
converge at all: the solve is then left at -ksp_max_it with -hc_ksp_fallback none -hc_ksp_fail warn,
and the table says so). Every configuration runs once per repeat, the repeats interleaved, so that
the machine's noise falls on all alike; times are the median ms per step of each run (from the
output's /stats table), given as the range over repeats. Writes docs/mcsor.md.
    scripts/mcsor_bench [--quick]     (--quick: one repeat, fewer steps)"""
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

REPO = Path(__file__).resolve().parent.parent
RANKS = (1, 2, 4)
PCS = ("sor", "hcmcsor")


def scenes(quick):
    hang = ["-options_file_yaml", REPO / "meshes" / "hanging.yaml"]
    stiff = ["-options_file_yaml", REPO / "meshes" / "stiff_drape.yaml", "-hc_ksp_fallback", "none", "-hc_ksp_fail", "warn"]
    return [
        ("hanging 32x32, h = 1e-3", hang + ["-hc_steps", 20 if quick else 60, "-ksp_rtol", "1e-8"]),
        ("hanging 32x32, h = 4e-3", hang + ["-hc_dt", "4e-3", "-hc_steps", 10 if quick else 30, "-ksp_rtol", "1e-8"]),
        ("stiff drape 32x32, h = 1/30", stiff + ["-hc_steps", 3 if quick else 6, "-ksp_rtol", "1e-6"]),
        ("stiff drape 64x64, h = 1/30", stiff + ["-hc_nx", 64, "-hc_ny", 64, "-hc_steps", 2 if quick else 4, "-ksp_rtol", "1e-6"]),
    ]


def run(work, args, pc, ranks, tag):
    out = work / f"{tag}.h5"
    runs.run(args + ["-ksp_type", "richardson", "-pc_type", pc, "-ksp_max_it", 2000, "-hc_output", out, "-hc_output_every", 1000],
             ranks, timeout=None, check=True)
    with h5py.File(out) as f:
        s = f["stats"][:]
    solved = s["ksp_iterations"] > 0  # a step whose guess already met the tolerance costs no sweep
    return {
        "ms": 1e3 * float(np.median(s["wall_seconds"])),
        "its": float(s["ksp_iterations"][solved].mean()) if solved.any() else 0.0,
        "failed": int((s["ksp_reason"] < 0).sum()),
        "steps": len(s),
        "residual": float(s["ksp_residual"].max()),
    }


def main(argv):
    quick = "--quick" in argv
    repeats = 1 if quick else 2
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for rep in range(repeats):
            for si, (name, args) in enumerate(scenes(quick)):
                for ranks in RANKS:
                    for pc in PCS:
                        r = run(work, args, pc, ranks, f"{si}-{pc}-{ranks}-{rep}")
                        results.setdefault((name, ranks, pc), []).append(r)
                        print(f"{name:28} {ranks} rank(s) {pc:8}: {r['its']:7.1f} its/solve, {r['failed']}/{r['steps']} not converged, "
                              f"max residual {r['residual']:.1e}, {r['ms']:.2f} ms/step", flush=True)
    lines = [
        "# SOR that stays Gauss-Seidel across ranks: PETSc's SOR against `-pc_type hcmcsor`",
        "",
        "Made by `scripts/mcsor_bench" + (" --quick" if quick else "") + "` (do not edit by hand). Richardson to the tolerance given, "
        "`-ksp_max_it 2000`; PETSc's `-pc_type sor` (the hybrid's default: a local forward sweep per rank, block Jacobi between ranks) "
        "against `-pc_type hcmcsor` (src/system/mcsor.c: multicolour 3x3-block SOR, forward sweep, omega 1, the rows coloured by their "
        "particles' input indices so that the sweep is the same on any number of ranks). "
        f"Iterations: mean over the solves that did any; time: median ms per step of a run, the range over {repeats} interleaved repeat(s) "
        "(2 shared cores: 4 ranks are oversubscribed, so times at 4 ranks measure the communication pattern more than the speed-up). "
        "'not conv.' counts the steps whose solve stopped at `-ksp_max_it` (with `-hc_ksp_fallback none -hc_ksp_fail warn`), and 'max res.' "
        "is the largest true relative residual a step was left with.",
        "",
        "| scene | ranks | SOR its/solve | hcmcsor its/solve | SOR not conv. | hcmcsor not conv. | SOR max res. | hcmcsor max res. | SOR ms/step | hcmcsor ms/step | time hcmcsor/SOR |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, _ in scenes(quick):
        for ranks in RANKS:
            a, b = results[(name, ranks, "sor")], results[(name, ranks, "hcmcsor")]

            def rng(rs):
                lo, hi = min(r["ms"] for r in rs), max(r["ms"] for r in rs)
                return f"{lo:.2f}" if len(rs) == 1 else f"{lo:.2f}-{hi:.2f}"

            ratio = [rb["ms"] / ra["ms"] for ra, rb in zip(a, b)]
            lines.append(f"| {name} | {ranks} | {a[0]['its']:.1f} | {b[0]['its']:.1f} | {a[0]['failed']}/{a[0]['steps']} | {b[0]['failed']}/{b[0]['steps']} | "
                         f"{a[0]['residual']:.1e} | {b[0]['residual']:.1e} | {rng(a)} | {rng(b)} | "
                         + (f"{min(ratio):.2f}" if len(ratio) == 1 else f"{min(ratio):.2f}-{max(ratio):.2f}") + " |")
    lines += ["", "Iterations per solve at 2 and 4 ranks relative to 1 rank:", "",
              "| scene | SOR 2 ranks | SOR 4 ranks | hcmcsor 2 ranks | hcmcsor 4 ranks |", "|---|---|---|---|---|"]
    for name, _ in scenes(quick):
        def rel(pc, n):
            one = results[(name, 1, pc)][0]["its"]
            return f"{results[(name, n, pc)][0]['its'] / one:.3f}" if one else "-"
        lines.append(f"| {name} | {rel('sor', 2)} | {rel('sor', 4)} | {rel('hcmcsor', 2)} | {rel('hcmcsor', 4)} |")
    (REPO / "docs" / "mcsor.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {REPO / 'docs' / 'mcsor.md'}")


if __name__ == "__main__":
    main(sys.argv[1:])
