"""The distributed set-up measured side by side in one run (a benchmark, not a test): peak memory
per rank, set-up and partition time, edge cut and balance of every partitioner at 1, 2 and 4 ranks
(4 oversubscribed on this 2-core machine) on the scaling study's scene (1 cm spacing, hybrid,
h = 2e-4 s, 2 steps). With --compare EXE, the same runs of another executable (an older build)
beside them. Writes docs/setup.md (issue 15)."""
import argparse
import re
import statistics
import sys
import tempfile
from pathlib import Path

import h5py
from hycloth import runs

REPO = Path(__file__).resolve().parent.parent
MEMORY = re.compile(r"^Maximum \(over computational time\) process memory:\s+total (\S+) max (\S+) min (\S+)", re.M)


def scene(n):
    return ["-hc_nx", n, "-hc_ny", n, "-hc_width", 0.01 * (n - 1), "-hc_height", 0.01 * (n - 1), "-hc_dt", "2e-4",
            "-hc_steps", "2", "-hc_output_every", "2", "-hc_ksp_fail", "warn", "-hc_progress", "false", "-memory_view"]


def mesh_file(work, n):
    """The scene's N x N grid, 1 cm apart, as a mesh file of quads (vertices row by row, then faces)"""
    path = work / f"grid{n}.obj"
    if not path.exists():
        with open(path, "w") as f:
            for j in range(n):
                f.write("".join(f"v {0.01 * i:.2f} 0 {-0.01 * j:.2f}\n" for i in range(n)))
            for j in range(n - 1):
                f.write("".join(f"f {j * n + i + 1} {j * n + i + 2} {(j + 1) * n + i + 2} {(j + 1) * n + i + 1}\n" for i in range(n - 1)))
    return path


def mesh_scene(work, n):
    return ["-hc_mesh", mesh_file(work, n), "-hc_pin_indices", f"0,{n - 1}", "-hc_dt", "2e-4", "-hc_steps", "2", "-hc_output_every", "2",
            "-hc_ksp_fail", "warn", "-hc_progress", "false", "-memory_view"]


def measure(work, exe, n, ranks, partition, repeats, from_file=False):
    """The median over `repeats` runs of each figure, and the spread of the set-up time."""
    rows = []
    for k in range(repeats):
        out, log = work / f"m{n}_{ranks}_{partition}_{k}.h5", work / f"m{n}_{ranks}_{partition}_{k}.py"
        args = (mesh_scene(work, n) if from_file else scene(n)) + (["-hc_partition", partition] if ranks > 1 else [])
        env = {"LD_LIBRARY_PATH": Path(exe).parent} if exe else None  # its own library, not this build's
        result = runs.run(args, ranks, cwd=work, exe=exe, env=env, output=out, log_view=log, timeout=None, check=True)
        total, most, least = map(float, MEMORY.search(result.stdout).groups())
        with h5py.File(out, "r") as f:
            s = f["stats"][()]
            attrs = dict(f.attrs)
        # an older build may lack the events
        events = lambda name: result.log_view.time(name, "Main Stage") if result.log_view.per_rank(name, "Main Stage", "time") else float("nan")
        rows.append({"most": most / 2**20, "least": least / 2**20, "setup": events("ClothSetUp"), "partition": events("ClothPartition"),
                     "cut": int(attrs["edge_cut"]), "imbalance": float(attrs["load_imbalance"]),
                     "rows": (int(s["implicit_rows_max"][-1]) / max(1, int(s["implicit_rows_min"][-1]))) if "implicit_rows_max" in s.dtype.names else float("nan")})
        out.unlink()
    row = {key: statistics.median(r[key] for r in rows) for key in rows[0]}
    row["setup_spread"] = max(r["setup"] for r in rows) - min(r["setup"] for r in rows)
    return row


def table_line(n, label, ranks, partition, r, one):
    """A line of the table: the figures of `measure`, "-" for one a build does not log; `one` is the
    1-rank run's largest peak (None: no 1-rank run)"""
    def figure(value, form):
        return format(value, form) if value == value else "-"
    ratio = f"{r['most'] / one:.2f}" if one else "-"
    return (f"| {n} | {n * n} | {label} | {ranks}{' (oversubscribed)' if ranks > 2 else ''} | {partition} | {r['most']:.0f} | {r['least']:.0f} | "
            f"{r['most'] / r['least']:.2f} | {ratio} | {figure(r['setup'], '.2f')} | {figure(r['partition'], '.3f')} | {r['cut']} | "
            f"{r['imbalance']:.3f} | {figure(r['rows'], '.2f')} |")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="1000,2000", help="grid sides (default 1000,2000: 1M and 4M particles)")
    p.add_argument("--ranks", default="1,2,4")
    p.add_argument("--partitions", default="metis,ptscotch,grid")
    p.add_argument("--repeats", type=int, default=1, help="runs of each configuration; the median is kept")
    p.add_argument("--compare", type=Path, help="another executable to run beside this build (e.g. an older one), with its library beside it")
    p.add_argument("--compare-label", help="what the compared executable is, for the table's note (default: its path)")
    p.add_argument("--compare-partitions", default="metis", help="the partitions to run it with (default metis, which every build has)")
    p.add_argument("--mesh-sizes", default="1000", help="grid sides of the same scene read from a mesh file (default 1000; none: no such table)")
    p.add_argument("--compare-mesh", type=Path, help="another executable to run beside this build on the mesh files (e.g. the build before the chunked reader)")
    p.add_argument("--compare-mesh-label", help="what --compare-mesh is, for the table's note")
    p.add_argument("--out", type=Path, default=REPO / "docs" / "setup.md")
    a = p.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    ranks_list = [int(r) for r in a.ranks.split(",")]
    partitions = a.partitions.split(",")
    exes = [("this build", None)] + ([("compared", a.compare)] if a.compare else [])
    lines = ["# The distributed set-up", "",
             "Made by `scripts/setup_bench` (a benchmark, not a test; one run per line unless `--repeats` says otherwise, on this 2-core",
             "machine, 4 ranks oversubscribed). The scene is the scaling study's: an N x N grid 1 cm apart, hybrid, h = 2e-4 s, 2 steps, with",
             "output. Memory is each process's peak resident size (PETSc's `-memory_view` maximum) for the largest and the smallest rank, and",
             "its ratio to the 1-rank run of the same build. Set-up is the `ClothSetUp` event (mesh, partition, distribution, split, system, contact)",
             "on the slowest rank, and partition is the `ClothPartition` event, in seconds (a build without these events shows -). Rows is the largest rank's implicit particles",
             "over the smallest rank's in the last step. Issue 15's targets are memory per rank at 2 ranks at most 0.6 of the 1-rank run,",
             "rank 0 within 1.2 of the others, and 4M particles running on 2 ranks.", ""]
    if a.compare:
        lines += [f"`compared` is {a.compare_label or f'`{a.compare}`'}, run with the same arguments.", ""]
    header = ["| N | particles | build | ranks | partition | peak MB (largest rank) | peak MB (smallest) | largest / smallest | largest / 1 rank | set-up s | partition s | edge cut | load imbalance | rows max/min |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += header
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for n in sizes:
            for label, exe in exes:
                one = None
                for ranks in ranks_list:
                    for partition in ((a.compare_partitions.split(",") if exe else partitions) if ranks > 1 else ["-"]):
                        r = measure(work, exe, n, ranks, partition, a.repeats)
                        if ranks == 1:
                            one = r["most"]
                        line = table_line(n, label, ranks, partition, r, one)
                        lines.append(line)
                        print(line, flush=True)
        mesh_sizes = [] if a.mesh_sizes == "none" else [int(x) for x in a.mesh_sizes.split(",")]
        if mesh_sizes:
            lines += ["", "## The same scene from a mesh file", "",
                      "The N x N grid written as a mesh file of quads (`-hc_mesh`, its two top corners pinned), every other figure as above;",
                      "METIS on more than one rank. Every rank reads its own chunk of the file (docs/distributed.md)."
                      + (f" `compared` is {a.compare_mesh_label or f'`{a.compare_mesh}`'}." if a.compare_mesh else ""), "",
                      *header]
        for n in mesh_sizes:
            for label, exe in [("this build", None)] + ([("compared", a.compare_mesh)] if a.compare_mesh else []):
                one = None
                for ranks in ranks_list:
                    partition = "metis" if ranks > 1 else "-"
                    r = measure(work, exe, n, ranks, partition, a.repeats, from_file=True)
                    one = r["most"] if ranks == 1 else one
                    line = table_line(n, label, ranks, partition, r, one)
                    lines.append(line)
                    print(line, flush=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    sys.exit(main())
