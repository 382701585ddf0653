"""Runs every scene of meshes/*.yaml, draws a late frame of each into docs/images/, and writes
docs/scenes.md: what each scene is (its file's first comment), the command that runs it, the
picture, and what the run measured. A figure-maker, not a test (tests/test_scenes.py smoke-runs
every scene)."""
import argparse
import subprocess
import sys
import time
from pathlib import Path

import h5py

import hycloth
from hycloth.intersections import frames_with_crossings
from hycloth import runs

REPO = Path(__file__).resolve().parent.parent
PYTHON = runs.PYTHON
# the paper's scenes first, then ours; the default scene is meshes/hanging.yaml
ORDER = ["pendulum", "drape_25x9", "drape_32x32", "flag", "tablecloth", "flag_hem", "sphere_drape", "hanging", "fold", "twist"]
# the self-collision test scenes (issue 18): drawn at the frame where most faces cross, as the exact check finds them
SELF_SCENES = ("fold", "twist")


def describe(scene):
    lines = []
    for line in scene.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("# ").rstrip())
    return " ".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--work", type=Path, default=REPO / "build" / "scenes", help="where the runs write (default build/scenes)")
    args = p.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    images = REPO / "docs" / "images"
    images.mkdir(parents=True, exist_ok=True)
    scenes = sorted((REPO / "meshes").glob("*.yaml"), key=lambda s: ORDER.index(s.stem) if s.stem in ORDER else len(ORDER))
    text = ["# Scenes", "",
            f"Made by `scripts/scenes` on this machine: do not edit by hand. Each scene is a YAML file of options in `meshes/`, "
            "run from the repository's top directory with the command shown (its output lands in the working directory); "
            "any value can be overridden after the file, e.g. `-hc_steps 500`. The pictures are a late frame drawn by "
            "`python -m hycloth render`, coloured by the strain of the structural springs, or, where it says so, by "
            "implicit (red) and explicit (blue) particles.", ""]
    for scene in scenes:
        out = args.work / f"{scene.stem}.h5"
        start = time.perf_counter()
        runs.run(["-options_file_yaml", scene], ranks=None, cwd=args.work, output=out, timeout=None, check=True)
        wall = time.perf_counter() - start
        coloring = "implicit" if scene.stem in ("flag", "pendulum", "flag_hem") else "strain"
        png = images / f"{scene.stem}.png"
        step, crossing = [], ""
        if scene.stem in SELF_SCENES:
            with hycloth.open(out) as run:
                found, frames = frames_with_crossings(run), len(run.steps)
            if found:
                worst = max(found, key=found.get)
                step = ["--step", str(worst)]
                crossing = (f" Without self-collision (this run) the exact check (`hycloth.intersections`) finds crossing faces in {len(found)} of the "
                            f"{frames} frames, the first at step {min(found)} ({found[min(found)]} pairs of faces); the picture is step {worst}, "
                            f"where {found[worst]} pairs cross.")
        subprocess.run([str(PYTHON), "-m", "hycloth", "render", str(out), "-o", str(png), "--size", "800x600", "--color", coloring] + step,
                       check=True, stdout=subprocess.DEVNULL)
        with hycloth.open(out) as run:
            effects = run.options.get("hc_effects", "gravity")  # the options as the run read them
        with h5py.File(out, "r") as f:
            s = f["stats"][:]
            free = f.attrs["particles"] - len(f["mesh/pinned"])
            springs = f.attrs["springs_structural"] + f.attrs["springs_shear"] + f.attrs["springs_bending"]
            row = (f"{f.attrs['particles']} particles, {springs} springs; {f.attrs['integrator'].decode()}, dt {f.attrs['dt']:g} s, "
                   f"{len(s)} steps ({s['time'][-1]:g} s simulated) in {wall:.1f} s of wall time on 1 rank; effects: {effects}. "
                   f"Implicit particles: {100 * s['implicit_particles'].mean() / free:.1f}% on average "
                   f"(from {100 * s['implicit_particles'].min() / free:.1f}% to {100 * s['implicit_particles'].max() / free:.1f}%), "
                   f"in {s['subregions'].mean():.2f} subregions on average (at most {s['subregions'].max()}); "
                   f"KSP iterations {s['ksp_iterations'].mean():.1f} on average, {s['ksp_iterations'].max()} at most." + crossing)
        text += [f"## {scene.stem}", "", describe(scene), "", "```", f"build/hycloth -options_file_yaml meshes/{scene.name}", "```", "",
                 row, "", f"![{scene.stem}](images/{scene.stem}.png)" + (" (implicit red, explicit blue)" if coloring == "implicit" else ""), ""]
        print(f"{scene.stem}: {wall:.1f} s", flush=True)
    (REPO / "docs" / "scenes.md").write_text("\n".join(text))
    print(f"wrote {REPO / 'docs' / 'scenes.md'}")


if __name__ == "__main__":
    sys.exit(main())
