"""Assembly off the critical path: ClothAssembly as a share of ClothStep, before and after the
matrix kept its pattern (-hc_system_pattern), measured side by side in one run.

A benchmark, not a test. Each scene runs on 1 rank with the executable of the code before (a build
directory given by --before, or --before-rev: a commit, exported and built once into
/tmp/hycloth-before-REV) and with this
tree's build/hycloth under each pattern asked for; -log_view (PETSc's Python format) gives the
events' times in the stage "Cloth steps" (every step but the first, which builds the matrix and
the solver) and ClothPrealloc's count over the run (the code before has no such event: its count
is the number of new matrices, not measured); /usr/bin/time gives the peak memory. The scenes are
repeated --repeat times, alternating the codes, and the table gives each figure's range.
Writes docs/assembly.md.

  scripts/assembly_bench --before-rev 33e669b     (the main branch before the pattern was kept)
"""
import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from hycloth import runs

REPO = Path(__file__).resolve().parent.parent
SCENES = {
    # the README's batch scene, 2 mm apart: stiff for its mass, the solve dominates
    "batch 1000x1000 (README)": ["-hc_nx", "1000", "-hc_ny", "1000", "-hc_width", "2", "-hc_height", "2", "-hc_dt", "2e-4"],
    # docs/scaling.md's cloth, 1 cm apart: 30% implicit, the set churning
    "hanging 1000x1000 at 1 cm (scaling.md)": ["-hc_nx", "1000", "-hc_ny", "1000", "-hc_width", "9.99", "-hc_height", "9.99", "-hc_dt", "2e-4"],
    "stiff_drape N=128": ["-options_file_yaml", str(REPO / "meshes" / "stiff_drape.yaml"), "-hc_nx", "128", "-hc_ny", "128"],
    # a small moving cloth whose set changes in nearly every step
    "hanging 32x32": ["-options_file_yaml", str(REPO / "meshes" / "hanging.yaml")],
}
EVENTS = ["ClothAssembly", "ClothPrealloc", "ClothSolve", "ClothCriterion", "ClothForces"]


def run(exe, args, work):
    log = work / "lv.py"
    line = ["/usr/bin/time", "-f", "MAXRSS %M", str(exe), *args, "-hc_output", "none", "-hc_ksp_fail", "warn", "-log_view", f":{log}:ascii_info_detail"]
    proc = subprocess.run(line, cwd=work, env=runs.environment(), capture_output=True, text=True, timeout=None)
    if proc.returncode:
        sys.exit(f"{' '.join(line)} failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    rss = int(proc.stderr.rsplit("MAXRSS", 1)[1].split()[0]) / 2**20  # GiB
    lv = runs.read_log_view(log)
    stage = "Cloth steps"
    row = {e: lv.time(e, stage) for e in EVENTS + ["ClothStep"]}
    row["steps"] = lv.count("ClothStep", stage)
    counted = any("ClothPrealloc" in lv.events(s) for s in lv.stages)
    row["prealloc"] = sum(lv.count("ClothPrealloc", s) for s in lv.stages) if counted else None
    row["rss"] = rss
    return row


def build_before(rev):
    """The build directory of commit `rev`, exported and built once (not a worktree: nothing of it is
    checked out here)"""
    src = Path(tempfile.gettempdir()) / f"hycloth-before-{rev}"
    if not (src / "build" / "hycloth").exists():
        src.mkdir(exist_ok=True)
        archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
        subprocess.run(["cmake", "-S", str(src), "-B", str(src / "build"), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=RelWithDebInfo"], check=True,
                       stdout=subprocess.DEVNULL)
        subprocess.run(["cmake", "--build", str(src / "build")], check=True, stdout=subprocess.DEVNULL)
    return src / "build"


def span(values, fmt):
    lo, hi = min(values), max(values)
    return fmt.format(lo) if fmt.format(lo) == fmt.format(hi) else f"{fmt.format(lo)}-{fmt.format(hi)}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="build directory of the code before (its hycloth is run)")
    parser.add_argument("--before-rev", default="33e669b", help="else: the commit of the code before, built once")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--big-steps", type=int, default=None, help="steps of the 1000x1000 scenes (default --steps)")
    parser.add_argument("--stiff-steps", type=int, default=None, help="steps of stiff_drape (default --steps)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--big-repeat", type=int, default=None, help="repeats of the 1000x1000 scenes (default --repeat)")
    parser.add_argument("--patterns", default="superset,exact", help="this tree's patterns to run")
    parser.add_argument("--scenes", default=",".join(SCENES), help="comma-separated scene names")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "assembly.md")
    args = parser.parse_args()
    if args.before is None:
        args.before = build_before(args.before_rev)
    codes = [("before", args.before / "hycloth", [])] + [(f"after, {p}", REPO / "build" / "hycloth", ["-hc_system_pattern", p])
                                                        for p in args.patterns.split(",")]
    rows = []
    for name in args.scenes.split(","):
        steps = args.big_steps if args.big_steps and "1000" in name else args.steps
        steps = args.stiff_steps if args.stiff_steps and "stiff" in name else steps
        repeat = args.big_repeat if args.big_repeat and "1000" in name else args.repeat
        repeat = 1 if "stiff" in name else repeat  # minutes a run
        results = {code: [] for code, _, _ in codes}
        for _ in range(repeat):
            for code, exe, extra in codes:
                with tempfile.TemporaryDirectory() as tmp:
                    r = run(exe, SCENES[name] + ["-hc_steps", str(steps)] + extra, Path(tmp))
                results[code].append(r)
                print(f"{name:38} {code:18} {r['ClothStep'] / r['steps']:.4f} s/step, assembly {100 * r['ClothAssembly'] / r['ClothStep']:.1f}%, "
                      f"solve {100 * r['ClothSolve'] / r['ClothStep']:.1f}%, preallocations {r['prealloc']}, {r['rss']:.2f} GiB", flush=True)
        for code, _, _ in codes:
            rs = results[code]
            rows.append([name, f"{steps} x {repeat}", code, span([r["ClothStep"] / r["steps"] for r in rs], "{:.3f}"),
                         span([100 * r["ClothAssembly"] / r["ClothStep"] for r in rs], "{:.1f}%"),
                         span([100 * r["ClothSolve"] / r["ClothStep"] for r in rs], "{:.1f}%"),
                         "not counted" if rs[0]["prealloc"] is None else span([r["prealloc"] for r in rs], "{}"),
                         span([r["rss"] for r in rs], "{:.2f}")])
        write(args, rows)  # after every scene, so a long study shows what it has
    print(f"wrote {args.out}")


def write(args, rows):
    head = ["scene", "steps x runs", "code", "s/step", "ClothAssembly", "ClothSolve", "preallocations", "peak GiB"]
    table = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows]
    text = f"""# Assembly off the critical path

Made by `scripts/assembly_bench.py` on this machine (2 cores, shared): do not edit by hand.

Each scene on 1 rank, `-hc_output none`, the runs of the codes alternating; a range is the
spread over the runs (the machine is shared with other work: timings are noisy). "before" is the code before the matrix kept its pattern (a new matrix,
preallocated exactly, whenever the implicit springs changed); "after" is this tree with the
pattern named. s/step and the shares are of the stage "Cloth steps" of `-log_view` (every step
but the first); ClothAssembly includes ClothPrealloc (making and preallocating a new matrix),
counted over the whole run. The target of issue 14 was ClothAssembly at most 15% of the step at
1000x1000 on 1 rank. The rule that picks the pattern: docs/method.md ("The matrix's pattern").

{chr(10).join(table)}
"""
    args.out.write_text(text)


if __name__ == "__main__":
    main()
