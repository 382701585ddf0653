"""Strong and weak scaling of hycloth: implicit + CG and hybrid + SOR, time split by event.

A benchmark, not a test. Every run is the hanging cloth with a fixed spacing of 1 cm (so a
particle's mass, and the criterion's verdicts, do not change with the size), -hc_dt 2e-4, a few
steps. The time per step is the median of the steps after the first (the first one builds the
matrix); the split by event comes from -log_view (the python format) of the stage "Cloth steps",
which leaves the first step out, the slowest rank's time. Each configuration runs --repeats
times: the table gives the median run (by time per step) and the spread of the times. Set-up is
the ClothSetUp event, memory the largest rank's peak resident size (-memory_view).
Writes docs/scaling.csv, docs/scaling.png and docs/scaling.md.
"""
import argparse
import csv
import os
import re
import subprocess
import statistics
import sys
import tempfile
from pathlib import Path

import h5py
from hycloth import runs, scaling_model

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
EVENTS = ["ClothForces", "ClothCriterion", "ClothSubregions", "ClothAssembly", "ClothSolve", "ClothGhostExch", "ClothOutput"]
METHODS = {"implicit+CG": ["-hc_integrator", "implicit"], "hybrid+SOR": ["-hc_integrator", "hybrid"]}
MEMORY = re.compile(r"^Maximum \(over computational time\) process memory:\s+total \S+ max (\S+) min (\S+)", re.M)
# the partition's weighing, for the balance study (docs/distributed.md)
BALANCE = {"by particles": ["-hc_partition_weights", "none"], "weighed (default)": [],
           "weighed, -hc_rebalance 2": ["-hc_rebalance", "2", "-hc_rebalance_threshold", "1.05"]}


def run_once(n, ranks, method, steps, work, extra=()):
    tag = f"{method}-{n}-{ranks}".replace("+", "_")
    out, log = work / f"{tag}.h5", work / f"{tag}.py"
    spacing = 0.01
    args = ["-hc_nx", n, "-hc_ny", n, "-hc_width", spacing * (n - 1), "-hc_height", spacing * (n - 1), "-hc_dt", "2e-4",
            "-hc_steps", steps, "-hc_output_every", steps, "-hc_ksp_fail", "warn", "-memory_view"] + METHODS[method] + list(extra)
    result = runs.run(args, ranks, cwd=work, output=out, log_view=log, timeout=None, check=True)
    most, least = map(float, MEMORY.search(result.stdout).groups())
    with h5py.File(out, "r") as f:
        s = f["stats"][:]
        row = {"particles": n * n, "grid": n, "ranks": ranks, "method": method, "steps": steps,
               "edge_cut": int(f.attrs["edge_cut"]), "load_imbalance": float(f.attrs["load_imbalance"]),
               "implicit_fraction": float(s["implicit_particles"].mean() / (n * n)),
               "rows_balance": float((s["implicit_rows_max"] / s["implicit_rows_min"].clip(1)).mean()),
               "ksp_iterations": float(s["ksp_iterations"][1:].mean()),
               "seconds_per_step": statistics.median(s["wall_seconds"][1:]),
               "rebalance_seconds": float(s["rebalance_seconds"].sum()),
               "setup_seconds": result.log_view.time("ClothSetUp", "Main Stage"),
               "memory_mb": most / 2**20, "memory_min_mb": least / 2**20}
    for e in EVENTS + ["ClothStep"]:  # the stage "Cloth steps": every step but the first; the slowest rank
        row[e] = result.log_view.time(e, "Cloth steps") / (steps - 1)
    # the model's inputs (hycloth.scaling_model): the partition's largest rank, and what a rank
    # communicates per step; PETSc counts a message (and its bytes) at its sender and receiver
    summary = result.log_view.events("Cloth steps")["summary"]
    row.update(rows_mean=float(s["implicit_particles"][1:].mean() / ranks), rows_max=float(s["implicit_rows_max"][1:].mean()),
               particles_max=n * n / ranks * row["load_imbalance"],
               sends=max(r["numMessages"] for r in summary) / 2 / (steps - 1),
               bytes=max(r["messageLength"] for r in summary) / 2 / (steps - 1),
               reductions=max(r["numReductions"] for r in summary) / (steps - 1))
    out.unlink()
    return row


def run(n, ranks, method, steps, work, repeats, extra=()):
    """The median of `repeats` runs by time per step, with the spread of the times over the median"""
    rows = sorted((run_once(n, ranks, method, steps, work, extra) for _ in range(repeats)), key=lambda r: r["seconds_per_step"])
    row = dict(rows[len(rows) // 2], repeats=repeats)
    row["spread"] = (rows[-1]["seconds_per_step"] - rows[0]["seconds_per_step"]) / row["seconds_per_step"]
    print(f"{method:12} {n:5}^2 on {ranks} rank(s) {' '.join(extra)}: {row['seconds_per_step']:.4f} s/step (spread {100 * row['spread']:.0f}%), "
          f"set-up {row['setup_seconds']:.2f} s, {row['memory_mb']:.0f} MB, implicit {100 * row['implicit_fraction']:.1f}%, "
          f"KSP {row['ksp_iterations']:.1f}", flush=True)
    return row


# Latency and bandwidth between 2 ranks here, and one all-reduce's: the model's network on this machine
PINGPONG = """
import sys, time
import numpy as np
from mpi4py import MPI
comm = MPI.COMM_WORLD
other = 1 - comm.rank

def half_round_trip(nbytes, reps):
    buf = np.zeros(max(nbytes // 8, 1))
    comm.Barrier()
    t = time.perf_counter()
    for _ in range(reps):
        if comm.rank == 0:
            comm.Send(buf, dest=other); comm.Recv(buf, source=other)
        else:
            comm.Recv(buf, source=other); comm.Send(buf, dest=other)
    return (time.perf_counter() - t) / (2 * reps)

small, large = half_round_trip(8, 20000), half_round_trip(1 << 22, 50)
x, y = np.ones(1), np.zeros(1)
comm.Barrier()
t = time.perf_counter()
for _ in range(20000):
    comm.Allreduce(x, y)
reduce = (time.perf_counter() - t) / 20000
if comm.rank == 0:
    print(small, (1 << 22) / (large - small), reduce)
"""


def measure_network(work):
    script = work / "pingpong.py"
    script.write_text(PINGPONG)
    out = subprocess.run(["mpiexec", "-n", "2", str(runs.PYTHON), str(script)], capture_output=True, text=True, check=True,
                              env=runs.environment(), timeout=600).stdout.split()
    alpha, beta, reduce = map(float, out)
    return scaling_model.Network(f"this machine (measured: {1e6 * alpha:.2f} us latency, {beta / 1e9:.1f} GB/s, "
                                 f"{1e6 * reduce:.2f} us per all-reduce of 2 ranks)", alpha, beta, reduce)


def costs_of(row):
    return scaling_model.calibrate(row["ClothStep"], row["ClothAssembly"], row["ClothSolve"], row["particles"], row["rows_mean"],
                                   row["ksp_iterations"])


def traffic_of(row):
    return scaling_model.Traffic(row["sends"], row["bytes"], row["reductions"])


def model_check(rows, network, cores):
    """Each measured run on more than one rank beside the model's prediction from the 1-rank run
    of its method and size (for weak scaling: the 1-rank run of its method), its partition and
    its message counts"""
    lines = ["| study | method | grid | ranks | measured s/step | model s/step | model / measured | model's communication |", "|---" * 8 + "|"]
    for r in rows:
        if r["ranks"] == 1 or r["study"] not in ("strong", "weak"):
            continue
        base = next(b for b in rows if b["ranks"] == 1 and b["method"] == r["method"] and b["study"] == r["study"]
                    and (r["study"] == "weak" or b["grid"] == r["grid"]))
        total, comm = scaling_model.predict(costs_of(base), r["ranks"], r["particles_max"], r["rows_max"], r["ksp_iterations"],
                                            traffic_of(r), network, cores)
        oversubscribed = " (oversubscribed)" if r["ranks"] > cores else ""
        lines.append(f"| {r['study']} | {r['method']} | {r['grid']}x{r['grid']} | {r['ranks']}{oversubscribed} | {r['ClothStep']:.4f} | "
                     f"{total:.4f} | {total / r['ClothStep']:.2f} | {100 * comm / total:.1f}% |")
    return "\n".join(lines)


PROJECTED_RANKS = [1, 4, 16, 64, 256, 1024]


def projection(rows, network, particles):
    """Strong scaling of `particles` and weak scaling at particles / 1024 per rank, to 1024 ranks,
    on `network`: the per-particle costs of the largest 1-rank strong run of each method, its
    message counts from the largest run on the most ranks, scaled by the geometry of the parts;
    the imbalance of particles and implicit rows as measured there"""
    lines = ["| study | method | particles | ranks | particles per rank | model s/step | efficiency | communication |", "|---" * 8 + "|"]
    for study in ("strong", "weak"):
        for method in METHODS:
            strong = [r for r in rows if r["study"] == "strong" and r["method"] == method]
            grid = max(r["grid"] for r in strong)
            base = next(r for r in strong if r["grid"] == grid and r["ranks"] == 1)
            far = max((r for r in strong if r["grid"] == grid), key=lambda r: r["ranks"])
            costs = costs_of(base)
            imbalance_n, imbalance_r = far["load_imbalance"], far["rows_max"] / far["rows_mean"]
            rows_fraction = base["rows_mean"] / base["particles"]
            first = None
            for ranks in PROJECTED_RANKS:
                n = particles if study == "strong" else particles / PROJECTED_RANKS[-1] * ranks
                traffic = scaling_model.project_traffic(traffic_of(far), far["particles"], far["ranks"], n, ranks)
                total, comm = scaling_model.predict(costs, ranks, n / ranks * (imbalance_n if ranks > 1 else 1),
                                                    n / ranks * rows_fraction * (imbalance_r if ranks > 1 else 1), base["ksp_iterations"],
                                                    traffic, network)
                first = first or total
                eff = first / (ranks * total) if study == "strong" else first / total
                lines.append(f"| {study} | {method} | {n:.3g} | {ranks} | {n / ranks:.3g} | {total:.4g} | {eff:.2f} | {100 * comm / total:.1f}% |")
    return "\n".join(lines)


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    first = min(r["grid"] for r in rows if r["study"] == "strong")  # the smallest strong-scaling cloth
    rows = [r for r in rows if r["study"] == "weak" or (r["study"] == "strong" and r["grid"] == first)]
    for kind, ax in zip(("strong", "weak"), axes[:2]):
        for method in METHODS:
            sel = sorted((r for r in rows if r["study"] == kind and r["method"] == method), key=lambda r: r["ranks"])
            if sel:
                ax.plot([r["ranks"] for r in sel], [r["seconds_per_step"] for r in sel], "o-", label=method)
        ax.set_xlabel("MPI ranks (2 cores: 4 ranks oversubscribed)")
        ax.set_ylabel("seconds per step")
        ax.set_xticks([1, 2, 4])
        ax.set_title(f"{kind} scaling")
        ax.grid(True, alpha=0.3)
        ax.legend()
    strong = sorted((r for r in rows if r["study"] == "strong"), key=lambda r: (r["method"], r["ranks"]))
    labels = [f"{r['method']}\n{r['ranks']} rk" for r in strong]
    bottom = [0.0] * len(strong)
    for e in EVENTS:
        share = [r[e] for r in strong]
        axes[2].bar(labels, share, bottom=bottom, label=e.replace("Cloth", ""))
        bottom = [b + s for b, s in zip(bottom, share)]
    axes[2].set_ylabel("seconds per step (after the first, slowest rank)")
    axes[2].set_title("strong scaling: time by event")
    axes[2].legend(fontsize=7)
    axes[2].tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def write_markdown(rows, path, args, network):
    def table(kind, grid=None):
        lines = ["| method | grid | particles | ranks | s/step | spread | efficiency | set-up s | peak MB per rank (max) | memory / 1 rank | "
                 "implicit | rows max/min | KSP its | edge cut | imbalance | " + " | ".join(e.replace("Cloth", "") for e in EVENTS) + " |",
                 "|---" * (15 + len(EVENTS)) + "|"]
        for method in METHODS:
            sel = sorted((r for r in rows if r["study"] == kind and r["method"] == method and (grid is None or r["grid"] == grid)),
                         key=lambda r: r["ranks"])
            if not sel:
                continue
            base = sel[0]
            for r in sel:
                ideal = base["seconds_per_step"] / r["ranks"] if kind == "strong" else base["seconds_per_step"]
                eff = ideal / r["seconds_per_step"]
                split = " | ".join(f"{100 * r[e] / r['ClothStep']:.0f}%" if r["ClothStep"] else "-" for e in EVENTS)
                lines.append(f"| {method} | {r['grid']}x{r['grid']} | {r['particles']} | {r['ranks']} | {r['seconds_per_step']:.4f} | "
                             f"{100 * r['spread']:.0f}% | {eff:.2f} | {r['setup_seconds']:.2f} | {r['memory_mb']:.0f} | "
                             f"{r['memory_mb'] / base['memory_mb']:.2f} | {100 * r['implicit_fraction']:.1f}% | {r['rows_balance']:.2f} | "
                             f"{r['ksp_iterations']:.1f} | {r['edge_cut']} | {r['load_imbalance']:.3f} | {split} |")
        return "\n".join(lines)

    def balance():
        sel = [r for r in rows if r["study"] == "balance"]
        if not sel:
            return "(not run: --balance)"
        lines = ["| partition | ranks | s/step | spread | rows max/min | rebalances' seconds | edge cut | KSP its |", "|---" * 8 + "|"]
        for r in sel:
            lines.append(f"| {r['balance']} | {r['ranks']} | {r['seconds_per_step']:.4f} | {100 * r['spread']:.0f}% | {r['rows_balance']:.2f} | "
                         f"{r['rebalance_seconds']:.2f} | {r['edge_cut']} | {r['ksp_iterations']:.1f} |")
        return "\n".join(lines)

    strong = "\n\n".join(f"### {n}x{n} particles\n\n{table('strong', n)}" for n in args.strong)

    text = f"""# Scaling

Made by `scripts/scaling{' ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else ''}` on this machine (2 cores): do not edit by hand.

Every run is the hanging cloth with 1 cm spacing (so a particle's mass, and with it the
criterion's verdicts, are the same at every size), `-hc_dt 2e-4`, {args.steps} steps, METIS
partitioning on more than one rank. Seconds per step is the median over the steps after the
first (which builds the matrix). Efficiency is the 1-rank time over (ranks x time) for strong
scaling and the 1-rank time over the time for weak scaling. The event columns are the share of
the step time spent in each `-log_view` event in the stage "Cloth steps" (every step but the
first; slowest rank); the rest is the energies, the update and the KSP's own reductions. Each
line is the median of {args.repeats} runs by time per step; spread is (slowest - fastest) / median of
them. Set-up is the `ClothSetUp` event (mesh, partition, distribution, split, system); peak MB is
the largest rank's peak resident size (`-memory_view`), and memory / 1 rank its ratio to the 1-rank
run's. Rows max/min is the largest rank's implicit particles over the smallest's, the mean over
the steps.

**4 ranks run on 2 cores** (oversubscribed, `--oversubscribe`): they time-share the cores, so
their numbers say how the code behaves with more parts, not how it would scale on 4 cores.

The partitioners (METIS, PT-Scotch, grid) are compared by edge cut, imbalance, set-up time and
memory per rank at 1M and 4M particles, and a mesh file's set-up beside the grid's, in
[setup.md](setup.md) (made by `scripts/setup_bench`).

## Strong scaling

{strong}

## Weak scaling (about {args.weak_per_rank} particles per rank)

{table('weak')}

![scaling](scaling.png)

## The partition's weighing (hybrid + SOR, {args.strong[0]}x{args.strong[0]}, 2 ranks)

By particles only (`-hc_partition_weights none`), weighed by the initial split's implicit particles
(the default), and weighed with `-hc_rebalance 2 -hc_rebalance_threshold 1.05` (a check every
other step); docs/distributed.md.

{balance()}

## A performance model, and where it says the code goes

`python/hycloth/scaling_model.py` models the slowest rank's step as compute plus communication:

    T(P) = c_particle n_max + (c_assembly + c_sweep its) r_max + sends alpha + bytes / beta + reductions alpha_reduce ceil(log2 P)

- **Compute.** c_particle is the seconds per particle and step of everything but the matrix
  (forces, criterion, subregions, output, the update); c_assembly per implicit row; c_sweep per
  implicit row and KSP iteration. All three come from the 1-rank run of the same method and size,
  where nothing is communicated. n_max and r_max are the largest rank's particles and implicit
  rows, from the partition. With more ranks than cores, the compute is multiplied by ranks /
  cores, since the ranks time-share the cores.
- **Communication.** sends and bytes are what one rank sends per step (the ghost exchanges and
  the MatMult's scatters), and reductions the all-reduces per step. These are the counts PETSc's
  log records for that run, not times. alpha and beta are the latency and bandwidth between two
  ranks; alpha_reduce is one stage of an all-reduce.

**The check.** For each measured run on more than one rank, the model's time from its method's
1-rank run, on this machine's network, is compared with the measured time. The network is
{network.name}. The time is `ClothStep` per step on the slowest rank (stage "Cloth steps").

{model_check(rows, network, os.cpu_count())}

What the model leaves out shows as the gap between the two columns:
- the cores' shared memory bandwidth: two ranks on this machine's two cores each run slower per
  particle than one rank alone;
- the waiting of a rank that finished early (the model takes the slowest rank's work, not its
  wait);
- noise, which this machine has plenty of.

**The projection** to {PROJECTED_RANKS[-1]} ranks for 10^8 particles, on {scaling_model.CLUSTER.name}:
- strong scaling of 10^8 particles, and weak scaling at 10^8 / {PROJECTED_RANKS[-1]} per rank;
- the per-particle and per-row costs are the largest 1-rank strong run's, that is, one core of
  this machine per rank;
- the message counts are the largest cloth's run on the most ranks, scaled by the parts'
  geometry: bytes with the largest part's cut boundary, up to 4 sqrt(n / P) particles for an
  inner part of a near-square grid of parts, and messages with its neighbours, up to 8;
- the implicit fraction, the particles' and rows' imbalance, and the KSP iterations are as
  measured there.

Efficiency is the model's 1-rank time over (ranks x time) for strong scaling, and the 1-rank time
over the time for weak scaling. The 1-rank line of the strong study is what one core would take
if it could hold 10^8 particles; it does not fit in memory, and is the model's base only.

{projection(rows, network, 1e8)}

Assumptions, beyond the calibration:
- **The cores.** Every rank computes at this machine's 1-rank rate. A full cluster node shares
  its memory bandwidth among its cores as this machine does; the model check above shows how
  much that costs here.
- **The iterations.** They do not grow with the rank count. SOR across ranks is block Jacobi,
  and with these nearly diagonal rows (h^2 k / m small, 4 to 5 iterations) the blocks barely
  matter: the measured iterations are the same at 1, 2 and 4 ranks.
- **Contention.** Messages do not contend in the network.
- **Reductions.** An all-reduce costs ceil(log2 P) stages of alpha_reduce.

Under those assumptions:
- the reductions' latency is what grows with the rank count;
- at 10^8 / 1024 particles per rank, a step is still tens of milliseconds of compute, against
  microseconds of messages, so the model sees no wall before 1024 ranks.

What the model cannot see would come first: load imbalance, which grows as the implicit set
moves (`-hc_rebalance` keeps it within its threshold), and the iterations of a stiffer solve.

How subregions that cross ranks are solved: in the default `-hc_subregion_solve global` every
implicit row is in one parallel KSP; PETSc's SOR is then block Jacobi across ranks (SOR inside
each rank's rows), so the more ranks, the weaker the SOR sweep and the more iterations it needs
to a given tolerance. With `-hc_subregion_solve local`, a subregion entirely inside one rank is
solved there with no communication, and the crossing ones by one parallel KSP over their rows
only. See docs/distributed.md.
"""
    path.write_text(text)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--strong", type=int, nargs="+", default=[1000, 2000], help="grid sides of the strong-scaling cloths (default 1000 2000: 1M and 4M)")
    p.add_argument("--weak-per-rank", type=int, default=250000, help="particles per rank in weak scaling (default 250000)")
    p.add_argument("--steps", type=int, default=6, help="steps per run (default 6)")
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 4])
    p.add_argument("--repeats", type=int, default=3, help="runs of each configuration; the median is reported (default 3)")
    p.add_argument("--balance", action=argparse.BooleanOptionalAction, default=True, help="the partition-weighing study (default on)")
    p.add_argument("--quick", action="store_true", help="small sizes, for a try-out: --strong 200 --weak-per-rank 10000")
    p.add_argument("--out", type=Path, default=DOCS, help="where the CSV, PNG and Markdown go (default docs/)")
    args = p.parse_args()
    if args.quick:
        args.strong, args.weak_per_rank = [200], 10000
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        network = measure_network(work)
        print(f"network: {network.name}", flush=True)
        for method in METHODS:
            for n in args.strong:
                for ranks in args.ranks:
                    rows.append(dict(run(n, ranks, method, args.steps, work, args.repeats), study="strong"))
            for ranks in args.ranks:
                n = int(round((args.weak_per_rank * ranks) ** 0.5))
                rows.append(dict(run(n, ranks, method, args.steps, work, args.repeats), study="weak"))
        if args.balance:
            for name, extra in BALANCE.items():
                rows.append(dict(run(args.strong[0], 2, "hybrid+SOR", args.steps, work, args.repeats, extra), study="balance", balance=name))
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "scaling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
        w.writeheader()
        w.writerows(rows)
    plot(rows, args.out / "scaling.png")
    write_markdown(rows, args.out / "scaling.md", args, network)
    print(f"wrote {args.out / 'scaling.csv'}, {args.out / 'scaling.png'}, {args.out / 'scaling.md'}")


if __name__ == "__main__":
    main()
