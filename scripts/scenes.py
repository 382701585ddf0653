"""Runs every scene of meshes/*.yaml, draws a late frame of each into docs/images/, and writes
docs/scenes.md: what each scene is (its file's first comment), the command that runs it, the
picture, and what the run measured. The self-collision scenes (SELF_SCENES) also run once without
the effect, and both runs get the exact crossing check. `--only fold,twist` runs only those and
replaces only their sections. A figure-maker, not a test (tests/test_scenes.py smoke-runs every
scene)."""
import argparse
import re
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
# the self-collision test scenes (issue 18): run with self-collision, as their files say, and once
# more without it, to show what it prevents
SELF_SCENES = ("fold", "twist")
PREAMBLE = ["# Scenes", "",
            "Made by `scripts/scenes` on this machine: do not edit by hand. Each scene is a YAML file of options in `meshes/`, "
            "run from the repository's top directory with the command shown (its output lands in the working directory); "
            "any value can be overridden after the file, e.g. `-hc_steps 500`. The pictures are a late frame drawn by "
            "`python -m hycloth render`, coloured by the strain of the structural springs, or, where it says so, by "
            "implicit (red) and explicit (blue) particles, or by the half of the rest mesh each face is in (`--color layers`).", ""]


def describe(scene):
    lines = []
    for line in scene.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("# ").rstrip())
    return " ".join(lines)


def timed_run(args, cwd, out):
    """Runs the executable on 1 rank (a singleton) into `out`; returns its wall time in seconds."""
    start = time.perf_counter()
    runs.run(args, ranks=None, cwd=cwd, output=out, timeout=None, check=True)
    return time.perf_counter() - start


def crossings_sentence(found, frames):
    """What the exact check found, in words, for a run with `frames` output steps."""
    if not found:
        return f"the exact check (`hycloth.intersections`) finds no crossing faces in any of the {frames} frames"
    return (f"the exact check (`hycloth.intersections`) finds crossing faces in {len(found)} of the {frames} frames, "
            f"the first at step {min(found)} ({found[min(found)]} pairs of faces)")


def self_collision(scene, out, work, stats):
    """For a self-collision scene (its run, with the effect, is `out`): what the effect did, the
    exact check of every frame, and the scene run once more without the effect. Returns the step to
    draw (the output step with the most self_contacts: where the layers press hardest), the text
    for the row, and whether the run with the effect is free of crossings."""
    with hycloth.open(out) as run:
        found, frames, steps = frames_with_crossings(run), len(run.steps), [int(k) for k in run.steps]
        effects = run.options.get("hc_effects", "gravity")
    contacts = dict(zip(stats["step"].tolist(), stats["self_contacts"].tolist()))
    draw = max(steps, key=lambda k: (contacts.get(k, 0), -k))  # the earliest of equals
    without = ",".join(e for e in effects.split(",") if e != "self")
    bare = work / f"{scene.stem}_without_self.h5"
    wall = timed_run(["-options_file_yaml", scene, "-hc_effects", without], work, bare)
    with hycloth.open(bare) as run:
        bare_found, bare_frames = frames_with_crossings(run), len(run.steps)
    print(f"{scene.stem}: with self-collision {crossings_sentence(found, frames)}; "
          f"without it (-hc_effects {without}, {wall:.1f} s) {crossings_sentence(bare_found, bare_frames)}", flush=True)
    text = (f" Self-collision repelled {int(stats['self_contacts'].sum())} pairs, each counted in every step it was repelled "
            f"(the sum of `self_contacts` over the steps), had impacts in {int((stats['self_impacts'] > 0).sum())} of the "
            f"{len(stats)} steps (`self_impacts` > 0) and kept {int(stats['self_frozen'].sum())} particles by its fail-safe, "
            f"likewise counted per step (the sum of `self_frozen`, in {int((stats['self_frozen'] > 0).sum())} steps); "
            f"{crossings_sentence(found, frames)}. Without self-collision (`-hc_effects {without}`, {wall:.1f} s of wall time) "
            f"{crossings_sentence(bare_found, bare_frames)}. The picture is step {draw}, the output step with the most "
            f"`self_contacts` ({contacts.get(draw, 0)} pairs repelled in that step), coloured by the half of the rest mesh "
            f"each face is in (`--color layers`, the legend says which).")
    return draw, text, not found


def section(scene, work, images):
    """Runs one scene and draws it: its lines of docs/scenes.md, and whether its checks passed."""
    out = work / f"{scene.stem}.h5"
    wall = timed_run(["-options_file_yaml", scene], work, out)
    with h5py.File(out, "r") as f:
        s = f["stats"][:]
    coloring = "implicit" if scene.stem in ("flag", "pendulum", "flag_hem") else "strain"
    png = images / f"{scene.stem}.png"
    step, extra, passed = [], "", True
    if scene.stem in SELF_SCENES:
        draw, extra, passed = self_collision(scene, out, work, s)
        coloring, step = "layers", ["--step", str(draw)]
    subprocess.run([str(PYTHON), "-m", "hycloth", "render", str(out), "-o", str(png), "--size", "800x600", "--color", coloring] + step,
                   check=True, stdout=subprocess.DEVNULL)
    with hycloth.open(out) as run:
        effects = run.options.get("hc_effects", "gravity")  # the options as the run read them
    with h5py.File(out, "r") as f:
        free = f.attrs["particles"] - len(f["mesh/pinned"])
        springs = f.attrs["springs_structural"] + f.attrs["springs_shear"] + f.attrs["springs_bending"]
        row = (f"{f.attrs['particles']} particles, {springs} springs; {f.attrs['integrator'].decode()}, dt {f.attrs['dt']:g} s, "
               f"{len(s)} steps ({s['time'][-1]:g} s simulated) in {wall:.1f} s of wall time on 1 rank; effects: {effects}. "
               f"Implicit particles: {100 * s['implicit_particles'].mean() / free:.1f}% on average "
               f"(from {100 * s['implicit_particles'].min() / free:.1f}% to {100 * s['implicit_particles'].max() / free:.1f}%), "
               f"in {s['subregions'].mean():.2f} subregions on average (at most {s['subregions'].max()}); "
               f"KSP iterations {s['ksp_iterations'].mean():.1f} on average, {s['ksp_iterations'].max()} at most." + extra)
    caption = {"implicit": " (implicit red, explicit blue)", "layers": " (the two halves of the rest mesh, blue and amber)"}.get(coloring, "")
    print(f"{scene.stem}: {wall:.1f} s", flush=True)
    return [f"## {scene.stem}", "", describe(scene), "", "```", f"build/hycloth -options_file_yaml meshes/{scene.name}", "```", "",
            row, "", f"![{scene.stem}](images/{scene.stem}.png)" + caption, ""], passed


def replace_sections(old, new):
    """`old` (docs/scenes.md's text) with the sections named in `new` ({name: text}) replaced, each
    keeping the blank lines that followed the old one; everything else stays byte for byte. A name
    with no section yet is added at the end."""
    chunks = re.split(r"(?m)^(?=## )", old)
    for k, chunk in enumerate(chunks):
        name = chunk.split("\n", 1)[0][3:].strip() if chunk.startswith("## ") else None
        if name in new:
            body = new.pop(name).rstrip("\n")
            chunks[k] = body + chunk[len(chunk.rstrip("\n")):]
    for body in new.values():
        if chunks and not chunks[-1].endswith("\n\n"):
            chunks[-1] = chunks[-1].rstrip("\n") + "\n\n"
        chunks.append(body.rstrip("\n") + "\n")
    return "".join(chunks)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--work", type=Path, default=REPO / "build" / "scenes", help="where the runs write (default build/scenes)")
    p.add_argument("--only", metavar="NAME[,NAME]",
                   help="run only these scenes (meshes/NAME.yaml) and replace only their sections of the existing docs/scenes.md")
    args = p.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    images = REPO / "docs" / "images"
    images.mkdir(parents=True, exist_ok=True)
    doc = REPO / "docs" / "scenes.md"
    scenes = sorted((REPO / "meshes").glob("*.yaml"), key=lambda s: ORDER.index(s.stem) if s.stem in ORDER else len(ORDER))
    if args.only is not None:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = [n for n in names if n not in {s.stem for s in scenes}]
        if unknown or not names:
            p.error(f"--only {args.only}: no scene {', '.join(unknown) or '(none named)'} in meshes/ "
                    f"(the scenes: {', '.join(s.stem for s in scenes)})")
        if not doc.is_file():
            p.error(f"--only replaces sections of {doc}, which does not exist: run without --only first")
        scenes = [s for s in scenes if s.stem in names]
    failed = []
    sections = {}
    for scene in scenes:
        lines, passed = section(scene, args.work, images)
        sections[scene.stem] = "\n".join(lines)
        if not passed:
            failed.append(scene.stem)
    if args.only is not None:
        doc.write_text(replace_sections(doc.read_text(), sections))
    else:
        doc.write_text("\n".join(PREAMBLE) + "\n" + "".join(text + "\n" for text in sections.values()).rstrip("\n") + "\n")
    print(f"wrote {doc}")
    if failed:
        print(f"with self-collision the exact check found crossing faces in: {', '.join(failed)} (docs/scenes.md says where)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
