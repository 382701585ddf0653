"""Benchmark, not a test (issue 16): what the default step costs against the paper's single
linearisation (-hc_newton_its 1), and what it buys. The default keeps the paper's step where it
gains no energy and iterates it (Newton on backward Euler) elsewhere (src/integrators/newton.c).
Side by side in one run, per scene at its own step: steps per second (the first step left out),
the ratio, the linearisations per step (mean and largest), and the largest rise of the total
energy (kinetic + elastic + gravity) over the run above the initial energy plus the work done on
the cloth from outside, in units of the cloth's energy scale S (as the blow-up check counts it).
Both runs are given -hc_blowup_energy_factor 1e6 so that the paper's step, which the check would
stop, is measured to the end. Writes docs/energy.md.
    scripts/energy_bench [--quick]"""
import argparse
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

REPO = Path(__file__).resolve().parents[1]
MESHES = REPO / "meshes"
# (name, options, steps): the paper's scenes, the stiff drape of issue 14, the 1e8 cloth
SCENES = [
    ("drape_25x9", ["-options_file_yaml", MESHES / "drape_25x9.yaml"], 1000),
    ("drape_32x32", ["-options_file_yaml", MESHES / "drape_32x32.yaml"], 300),
    ("flag", ["-options_file_yaml", MESHES / "flag.yaml"], 300),
    ("stiff_drape N=32, h=1/30", ["-options_file_yaml", MESHES / "stiff_drape.yaml", "-hc_nx", 32, "-hc_ny", 32], 60),
    ("stiff_drape N=64, h=1/30", ["-options_file_yaml", MESHES / "stiff_drape.yaml", "-hc_nx", 64, "-hc_ny", 64], 30),
    ("16x16, ks 1e8, kc 1e9, h=1/24", ["-hc_nx", 16, "-hc_ny", 16, "-hc_ks", 1e8, "-hc_kc", 1e9, "-hc_dt", 1 / 24, "-hc_pins", "top_left"], 48),
]
STEPS = {"default": [], "paper": ["-hc_newton_its", 1]}
REPEATS = 3


def run(work, options, steps, extra):
    out = work / "run.h5"
    out.unlink(missing_ok=True)
    runs.run([*options, "-hc_steps", steps, "-hc_output", out, "-hc_output_every", steps, "-hc_progress", "false",
              "-hc_blowup_energy_factor", 1e6, *extra], 1, timeout=None, check=True)
    with h5py.File(out) as f:
        s = f["stats"][:]
        mass, x0 = f["mesh/mass"][()], f["mesh/rest_position"][()]
        k0, p0 = float(f.attrs["initial_kinetic_energy"]), float(f.attrs["initial_potential_energy"])
    # the blow-up check's energy scale (src/integrators/blowup.c), for scenes with pins at rest
    scale = mass.sum() * 9.81 * np.linalg.norm(x0.max(axis=0) - x0.min(axis=0)) + k0 + abs(p0)
    # the rise above the initial energy and the work done on the cloth (stats external_work): what the check measures
    rise = s["kinetic_energy"] + s["potential_energy"] - (k0 + p0) - s["external_work"]
    return {"steps_per_s": 1 / s["wall_seconds"][1:].mean(), "lin": s["newton_iterations"], "gain": rise.max() / scale,
            "its": s["ksp_iterations"].mean()}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the first scene, 20 steps: checks the script runs")
    args = p.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, options, steps in SCENES[:1] if args.quick else SCENES:
            # three runs of each, alternating, the median rate kept: this machine's timings vary by tens of percent
            trials = [{k: run(work, options, 20 if args.quick else steps, extra) for k, extra in STEPS.items()} for _ in range(1 if args.quick else REPEATS)]
            m = {k: dict(trials[0][k], steps_per_s=float(np.median([t[k]["steps_per_s"] for t in trials]))) for k in STEPS}
            d, q = m["default"], m["paper"]
            rows.append((name, str(steps), f"{d['steps_per_s']:.4g}", f"{q['steps_per_s']:.4g}", f"{d['steps_per_s'] / q['steps_per_s']:.2f}",
                         f"{d['lin'].mean():.2f} / {d['lin'].max()}", f"{d['its']:.1f}", f"{q['its']:.1f}", f"{d['gain']:+.3g}", f"{q['gain']:+.3g}"))
            print(" | ".join(rows[-1]), flush=True)
    header = ("| scene | steps | steps / s, default | steps / s, paper's step | ratio | linearisations / step, mean / max | KSP its / step, default | paper's | "
              "largest energy rise / S, default | paper's |\n|---|---|---|---|---|---|---|---|---|---|\n")
    table = "".join("| " + " | ".join(r) + " |\n" for r in rows)
    if args.quick:
        print(header + table)
        return
    doc = REPO / "docs" / "energy.md"
    doc.write_text(
        "# What the default step costs, and what it buys\n\n"
        "Made by `scripts/energy_bench` (a benchmark, not a test; one rank, timings on this noisy 2-core machine: the median of three runs of\n"
        "each, the two alternating). The default keeps the paper's linearised step wherever it gains no energy (its end state's total energy is at most the start's\n"
        "plus the work done on the cloth), and elsewhere iterates it, Newton on backward Euler, until an iterate gains none or the residual is\n"
        "below `-hc_newton_rtol` (src/integrators/newton.c, docs/options.md). `paper's step` is `-hc_newton_its 1`. The energy rise is the\n"
        "largest total energy (kinetic + elastic + gravity) over the run above the initial energy plus the work done on the cloth from outside\n"
        "(stats `external_work`: the flag's wind), in units of the cloth's energy scale S, as the blow-up check measures it; negative is below.\n"
        "Both runs are given `-hc_blowup_energy_factor 1e6` so that the paper's step is measured to the end (on the defaults the check stops a\n"
        "rise above 1 S).\n\n"
        + header + table)
    print(f"Wrote {doc}")


if __name__ == "__main__":
    main()
