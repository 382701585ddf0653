"""Benchmark, not a test (issue 18): what self-collision (-hc_effects ...,self) costs, measured
side by side in one run from each run's -log_view and /stats. Two questions: how much of a step
the effect takes in the scenes it was made for (meshes/fold.yaml, meshes/twist.yaml, with and
without `self`, at 1 and 2 ranks; which of its phases, halo, broad, narrow, response, takes it;
how often the cloth touched, collided, needed the fail-safe), and what it costs when nothing
touches as the cloth grows (the fold's cloth at N x N, the first steps of its fall, before any
contact: the broad phase is a spatial hash, so the effect's time per particle should stay flat).
Times per step are ClothStep's in PETSc's "Cloth steps" stage over its count: every step but the
first, which builds the matrix; over ranks the slowest rank's. Writes docs/self_cost.md.
    scripts/self_cost [--quick]      (--quick: few steps, small sizes, nothing written)"""
import argparse
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

REPO = Path(__file__).resolve().parents[1]
MESHES = REPO / "meshes"
# the scenes, and their effects without self-collision
SCENES = {"fold": "gravity,box", "twist": "gravity,drag"}
PHASES = ("ClothSelfHalo", "ClothSelfBroad", "ClothSelfNarrow", "ClothSelfResponse")
STAGE = "Cloth steps"
# the size study: (N, ranks, repeats), the fold's cloth at N x N for SIZE_STEPS steps of its fall
SIZES = [(64, 1, 3), (128, 1, 3), (256, 1, 3), (512, 1, 1), (128, 2, 3), (256, 2, 1)]
SIZE_STEPS = 20
# between the scenes' two tables
SCENES_NOTE = ("`added` is what the effect costs the step in all: where it exceeds `self`, the difference is time billed to other events,\n"
               "at 2 ranks a rank waiting for the other at the next exchange after the effect (the ghost exchange, the criterion's sums).\n"
               "Inside the effect, as percentages of `self`, in the same runs:\n")


def run(work, scene, ranks, steps, extra):
    """One run of a scene: its -log_view and /stats read into a dict"""
    out, log = work / "run.h5", work / "lv.py"
    out.unlink(missing_ok=True)
    result = runs.run(["-options_file_yaml", MESHES / f"{scene}.yaml", *(["-hc_steps", steps] if steps else []), "-hc_output_every", 100000,
                       "-hc_progress", "false", *extra], ranks, cwd=work, output=out, log_view=log.name, timeout=None, check=True)
    lv = result.log_view
    with h5py.File(out) as f:
        s = f["stats"][:]
        particles = int(f.attrs["particles"])
    count = lv.count("ClothStep", STAGE)
    r = {"steps": count + 1, "particles": particles, "step": lv.time("ClothStep", STAGE) / count,
         "self": lv.time("ClothEffect_self", STAGE) / count, "solve": lv.time("ClothSolve", STAGE) / count,
         "ghost": lv.time("ClothGhostExch", STAGE) / count,
         "detect": lv.count("ClothSelfNarrow", STAGE) / count}
    r.update({p: lv.time(p, STAGE) / count for p in PHASES})
    r["ksp"] = float(s["ksp_iterations"][1:].mean())
    r["stiff"] = int((s["solver"][1:] > 0).sum())  # steps solved by the stiff KSP (docs/output.md)
    for name in ("self_contacts", "self_impacts", "self_frozen"):
        r[name] = s[name] if name in s.dtype.names else np.zeros(len(s), int)
    return r


def median(trials, key):
    return float(np.median([t[key] for t in trials]))


def pct(a, b):
    return f"{100 * a / b:.0f}" if b else "-"


def scenes_table(work, quick):
    """Two tables of the same runs: the step's time, and the effect's inside and counts"""
    times = ("| scene | ranks | steps | ms / step without | ms / step with | ratio | added ms / step (with - without) | self ms / step | "
             "self % of step | solve % of step (with) | ghost exchange ms / step, without / with |\n" + "|---" * 11 + "|\n")
    inside = ("| scene | ranks | halo | broad | narrow | response | rest | detect passes / step | steps with contacts | steps with impacts | "
              "fail-safe steps | particles kept (sum over steps, most in one) |\n" + "|---" * 12 + "|\n")
    for scene, plain in SCENES.items():
        for ranks in (1, 2):
            steps = 40 if quick else None
            wo = run(work, scene, ranks, steps, ["-hc_effects", plain])
            w = run(work, scene, ranks, steps, [])
            row = (scene, ranks, w["steps"], f"{1e3 * wo['step']:.3g}", f"{1e3 * w['step']:.3g}", f"{w['step'] / wo['step']:.2f}",
                   f"{1e3 * (w['step'] - wo['step']):.3g}", f"{1e3 * w['self']:.3g}", pct(w["self"], w["step"]), pct(w["solve"], w["step"]),
                   f"{1e3 * wo['ghost']:.2g} / {1e3 * w['ghost']:.2g}")
            times += "| " + " | ".join(map(str, row)) + " |\n"
            frozen = w["self_frozen"]
            row = (scene, ranks, *(pct(w[p], w["self"]) + " %" for p in PHASES), pct(w["self"] - sum(w[p] for p in PHASES), w["self"]) + " %",
                   f"{w['detect']:.1f}", int((w["self_contacts"] > 0).sum()), int((w["self_impacts"] > 0).sum()), int((frozen > 0).sum()),
                   f"{int(frozen.sum())}, {int(frozen.max())}")
            inside += "| " + " | ".join(map(str, row)) + " |\n"
            print(times.splitlines()[-1], "\n" + inside.splitlines()[-1], flush=True)
    return times, inside


def sizes_table(work, quick):
    header = ("| grid | particles | ranks | runs (median) | ms / step without | ms / step with | ratio | self ms / step | self % of step | "
              "self µs / particle | narrow % of self | solve % of step (with) | KSP its / step, stiff-KSP steps (without) | self contacts in the run |\n" + "|---" * 14 + "|\n")
    rows = []
    for n, ranks, repeats in ([(16, 1, 2), (32, 2, 1)] if quick else SIZES):
        grid = ["-hc_nx", n, "-hc_ny", n]
        trials = []
        for _ in range(repeats):  # the two alternating: this machine's timings vary by tens of percent
            trials.append({"without": run(work, "fold", ranks, SIZE_STEPS, [*grid, "-hc_effects", SCENES["fold"]]),
                           "with": run(work, "fold", ranks, SIZE_STEPS, grid)})
        wo = median([t["without"] for t in trials], "step")
        w = {k: median([t["with"] for t in trials], k) for k in ("step", "self", "solve", "ClothSelfNarrow")}
        particles = trials[0]["with"]["particles"]
        contacts = sum(int(t["with"]["self_contacts"].sum()) for t in trials)
        row = (f"{n}x{n}", particles, ranks, repeats, f"{1e3 * wo:.4g}", f"{1e3 * w['step']:.4g}", f"{w['step'] / wo:.2f}", f"{1e3 * w['self']:.4g}",
               pct(w["self"], w["step"]), f"{1e6 * w['self'] / particles:.2f}", pct(w["ClothSelfNarrow"], w["self"]), pct(w["solve"], w["step"]),
               f"{trials[0]['without']['ksp']:.2g}, {trials[0]['without']['stiff']} of {SIZE_STEPS - 1}", contacts)
        rows.append("| " + " | ".join(map(str, row)) + " |\n")
        print(rows[-1], end="", flush=True)
    return header + "".join(rows)


def machine():
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")), platform.machine())
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="40 steps of the scenes, two small grids: checks the script runs")
    args = p.parse_args()
    start, load0 = time.time(), os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        print("scenes")
        scenes = scenes_table(work, args.quick)
        print(f"\nsizes: the fold's cloth at N x N, {SIZE_STEPS} steps of its fall")
        sizes = sizes_table(work, args.quick)
    minutes, load1 = (time.time() - start) / 60, os.getloadavg()
    print("\n" + scenes[0] + "\n" + scenes[1] + "\n" + sizes + f"\n{minutes:.1f} minutes")
    if args.quick:
        return
    commit = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    doc = REPO / "docs" / "self_cost.md"
    doc.write_text(
        "# What self-collision costs\n\n"
        f"Made by `scripts/self_cost` (a benchmark, not a test; `{shlex.join(['scripts/self_cost', *sys.argv[1:]])}`, at {commit}, "
        f"{time.strftime('%Y-%m-%d')}, {minutes:.1f} minutes).\n"
        f"Machine: {machine()}; 1 and 2 MPI ranks as the tables say; other work ran on it (load average {load0[0]:.1f} at the start, "
        f"{load1[0]:.1f} at the end), so the timings are noisy: tens of percent.\n\n"
        "Times per step are `ClothStep`'s in PETSc's `Cloth steps` stage over its count (every step but the first, which builds the matrix),\n"
        "the slowest rank's (`-log_view`). `self` is the effect's event `ClothEffect_self` (all of it); halo, broad, narrow, response are\n"
        "its phases' events (`ClothSelfHalo`, `ClothSelfBroad`, `ClothSelfNarrow`, `ClothSelfResponse`) as percentages of it, `rest` what\n"
        "the effect spends outside them (the sums of pairs found over ranks, the fail-safe's bookkeeping). `detect passes / step`: how often\n"
        "the narrow phase ran per step (the repulsion's passes, the impact rounds, the fail-safe's passes). `solve`: `ClothSolve`, the hybrid's\n"
        "implicit solve. `without` runs the same scene without `self` (fold: `-hc_effects gravity,box`, twist: `-hc_effects gravity,drag`);\n"
        "the ratio is the step's time with over without. `ghost exchange`: `ClothGhostExch`, every update of the ghost particles. The counts are from `/stats`: steps with `self_contacts > 0`, with\n"
        "`self_impacts > 0`, with `self_frozen > 0` (the fail-safe), and the particles it kept.\n\n"
        "## The scenes\n\n"
        "`meshes/fold.yaml` (25x25, 1500 steps; its layers meet from step ~312) and `meshes/twist.yaml` (24x12, 3000 steps), whole, once each.\n\n"
        + scenes[0] + "\n" + SCENES_NOTE + "\n" + scenes[1] +
        f"\n## Size: the fold's cloth at N x N, before any contact\n\n"
        f"`meshes/fold.yaml` with `-hc_nx N -hc_ny N` (1 m square, so the spacing shrinks, and the thickness, a quarter of the shortest spring,\n"
        f"with it), {SIZE_STEPS} steps: the flat cloth falling, nothing touching (the last column counts the contacts, all runs of the row),\n"
        "so this is what the effect costs for nothing: building the halo, hashing every edge and triangle, querying the hash for every\n"
        "particle and edge. Each configuration run the given number of times, with and without alternating; the median kept. µs per particle\n"
        "is the effect's time per step over all the cloth's particles (at 2 ranks each rank has half). The step's time without the effect\n"
        "is mostly the hybrid's solve where it is large: the KSP column (`/stats` `ksp_iterations` and `solver`, steps 2 on, the first\n"
        "run without) says whether the solve iterated and whether it took the stiff KSP (`-hc_solver auto`, docs/solver.md), which sets up\n"
        "its preconditioner each step; a flat cloth in free fall can start at a converged system (0 iterations), which skips it.\n\n"
        + sizes)
    print(f"Wrote {doc}")


if __name__ == "__main__":
    main()
