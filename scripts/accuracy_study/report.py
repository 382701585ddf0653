"""docs/accuracy.md and its plots from the rows of study.py (or of its CSV): every
number on the page is computed here or in the modules it calls, none typed by hand."""
import math
from collections import defaultdict

from hycloth.accuracy import BLOWUP_FACTOR, FRAME, slope

from .plots import plot_fig2, plot_omega, plot_orders, plot_pareto
from .tables import (best_choice_table, by, e, fig2_table, good, method_summary, omega_table, pareto, pct,
                     reference_table, run_table)
from .verdicts import reading, verdicts


def references_of(rows):
    """Per scene: the reference's step and how much halving it changes the solution, from the
    reference rows (the check runs at twice the reference's step and is measured against it)."""
    found = {}
    for r in rows:
        if r["study"] == "reference" and r["method"] == "reference check":
            ref = next(x for x in rows if x["study"] == "reference" and x["scene"] == r["scene"] and x["method"] == "reference")
            found[r["scene"]] = {"dt": ref["dt"], "change": r["position_error"], "energy_change": r["energy_error"]}
    return found


def searches_of(rows):
    """(grid, method) -> [(dt, stable)] of the Fig. 2 step searches, in the order tried."""
    found = defaultdict(list)
    for r in rows:
        if r["study"] == "fig2 search":
            found[(r["grid"], r["method"])].append((r["dt"], bool(r["stable"])))
    return found


def slopes_of(orders):
    """Per method of the order study: the slope of log(error) against log(dt)."""
    slopes = {}
    for m in dict.fromkeys(r["method"] for r in orders):
        usable = [(r["dt"], r["position_error"]) for r in by(orders, method=m) if good(r) and r["position_error"] > 0]
        slopes[m] = slope(*zip(*usable)) if len(usable) >= 2 else math.nan
    return slopes


def reference_peaks(rows):
    peaks = [r.get("kinetic_peak", math.nan) for r in rows if r["study"] == "reference" and r["method"] == "reference"]
    peaks = [p for p in peaks if isinstance(p, float) and math.isfinite(p)]
    return f"{min(peaks):.2f} to {max(peaks):.2f}" if peaks else "-"


def reference_verdict(sweep, references, scenes):
    ratios = []
    for sc in scenes:
        errors = [r["position_error"] for r in by(sweep, scene=sc) if good(r) and r["position_error"] > 0]
        if errors and references[sc]["change"] > 0:
            ratios.append(min(errors) / references[sc]["change"])
    worst = min(ratios, default=math.nan)
    if worst >= 10:
        return f"at least {worst:.0f} in every scene, so the reference's own error does not touch the errors reported."
    return (f"only {worst:.2g} in the worst scene: there the smallest errors reported are within an order of magnitude "
            "of the reference's own change and should be read as upper bounds.")


def write(out, rows, plan, command, mode):
    references, searches = references_of(rows), searches_of(rows)
    minutes = max(r["elapsed_minutes"] for r in rows)
    large = [r for r in rows if r.get("grid") == 128]
    large_minutes = (max(r["elapsed_minutes"] for r in large) - max(r["elapsed_minutes"] for r in rows if r.get("grid") == 64)
                     if large and any(r.get("grid") == 64 for r in rows) else 0)
    images = out / "images"
    images.mkdir(parents=True, exist_ok=True)
    sweep = [r for r in rows if r["study"] == "sweep"]
    fig2 = [r for r in rows if r["study"] == "fig2"]
    orders = [r for r in rows if r["study"] == "order"]
    slopes = slopes_of(orders)
    scenes = [s.name for s in plan.scenes]
    sizes = plan.fig2_sizes
    plot_pareto(sweep, scenes, references, images / "accuracy_pareto.png")
    plot_omega(sweep, scenes, plan, images / "accuracy_omega.png")
    plot_fig2(fig2, images / "accuracy_fig2.png")
    plot_orders(orders, slopes, images / "accuracy_orders.png")

    durations = ", ".join(f"{s.name} {s.duration:g} s ({round(s.duration / FRAME)} frames)" for s in plan.scenes)
    text = [f"""# What accuracy costs in time

Made by `{command}` ({mode} set, {minutes:.1f} minutes, {len(rows)} runs{f"; the 128x128 part, which only `--large` runs, took {large_minutes:.1f} of them" if large else ""})
on this machine (2 cores, shared with other work while it ran): do not edit by hand. Every number and figure here comes from
`docs/accuracy.csv`, one row per run.

**In short.** {reading(sweep, fig2, scenes, sizes)} The verdicts at the end answer the
issue's questions, each with its numbers.

## How it is measured

- **Runs**: every run is 1 MPI rank, one at a time (sequential), `build/hycloth` with the scene
  file and the configuration's options. Scenes and simulated time: {durations}. A frame is
  written every {FRAME:g} s, and every step used divides that interval, so all runs of a scene
  have frames at the same times.
- **Error**: the RMS over particles and frames (the initial frame left out) of the distance
  between a run's positions and the reference's at the same time, divided by the cloth's size
  (the diagonal of its rest shape's bounding box). The **energy error** is the RMS over frames of
  the difference of total energy (kinetic + potential) from the reference's, divided by
  m_total g size.
- **Cost**: the sum of the steps' `wall_seconds` from `/stats` (set-up and output left out), the
  median of {plan.repeats} run(s) of the same configuration; then per simulated second, per frame and
  per step. **Implicit** is the mean share of free particles in the implicit system, **KSP its**
  the mean iterations per step. **Stable**: the run finished every step; a run stopped by
  hycloth's blow-up check counts as unstable and is kept in the CSV. The check runs with
  `-hc_blowup_factor {BLOWUP_FACTOR:g}`: a kinetic energy above {BLOWUP_FACTOR:g} x m_total g size stops the run. The
  references' kinetic energy peaks at {reference_peaks(rows)} of that scale (the CSV's
  `kinetic_peak`); the default factor, 10, lets explicit runs near their limit whose energy has
  grown several-fold pass as stable. Non-converged solves go on (`-hc_ksp_fail warn`); the CSV
  counts them (`ksp_failures`).
- **Configurations** (per scene): `explicit` (symplectic Euler) and `rk4` at steps
  {', '.join(f'{d:g}' for d in plan.explicit_dts)} and {', '.join(f'{d:g}' for d in plan.rk4_dts)} s, up to the first
  that blows up; `implicit` + CG (Jacobi) at `-ksp_rtol` {', '.join(f'{r:g}' for r in plan.cg_rtols)} and steps
  {', '.join(f'{d:g}' for d in plan.implicit_dts)} s; `hybrid` + Richardson/SOR with a fixed number of
  sweeps (`-ksp_norm_type none -ksp_max_it k`, `-pc_sor_omega w`) for k in {plan.sweeps} and w in
  {plan.omegas} at {plan.sor_dt:g} s, and k in {plan.side_sweeps}, w in {plan.side_omegas} at
  {', '.join(f'{d:g}' for d in plan.side_dts) or 'no other step'} s; `hybrid` + SOR to `-ksp_rtol 1e-6` (the default solver, without its CG fallback: `-hc_ksp_fallback none`) and `hybrid` + CG
  (symmetric SOR preconditioner, rtol 1e-6) at {', '.join(f'{d:g}' for d in plan.implicit_dts)} s.

## The reference and its convergence

The reference is RK4 at a step far below any other run's. The check is RK4 at twice that step,
measured against the reference: what halving the step changes (for a method of order p the
reference's own error is about that change over 2^p - 1). The ratio is the smallest error of the
sweep over that change: {reference_verdict(sweep, references, scenes)}

{reference_table(sweep, references, scenes)}

## Error against time

One curve per method: the runs of that method no other run of it beats on both cost and error
(its Pareto front); the faint points are all its stable runs. The dotted line is the
reference's own change when its step is halved.

![Pareto plots](images/accuracy_pareto.png)

### The cheapest way to a given accuracy

The cheapest stable run (wall seconds per simulated second) whose error is at most the bound;
"none" when no run reaches it.

{best_choice_table(sweep, scenes)}
"""]
    for sc in scenes:
        rows_sc = by(sweep, scene=sc)
        text.append(f"""### {sc}

Per method: how many runs (how many stable), the largest stable step, and its cheapest and its
most accurate stable run.

{method_summary(rows_sc)}

The Pareto front over all methods (cheapest first):

{run_table(pareto(rows_sc))}
""")
    text.append(f"""## SOR sweeps and the relaxation factor

The hybrid with k fixed SOR sweeps per step at {plan.sor_dt:g} s, error against the number of sweeps for
each omega; the dashed line is the same step with the solve taken to rtol 1e-6. A sweep costs the
same whatever omega, so a smaller error at the same k is more accuracy per sweep.

![omega](images/accuracy_omega.png)
""")
    for sc in scenes:
        text.append(f"**{sc}** (error):\n\n{omega_table(sweep, sc, plan)}\n")

    text.append(f"""## The paper's Fig. 2: time per frame and per step

The pendulum scene (`meshes/pendulum.yaml`: a 1 m cloth pinned at one corner, released from
horizontal) at n x n particles, the same cloth and material at every n (so a particle's mass
falls as 1/n^2 and the explicit methods' stable step shrinks). Frames timed: {', '.join(f'{n}x{n}: {plan.fig2_frames[n]}' for n in sizes)}
({FRAME:g} s each). Each method runs at its **largest stable step**, found by search: the
candidate steps {', '.join(f'{d:g}' for d in plan.candidate_dts)} s (each divides
the frame interval) are tried from the largest down, each over the whole run, and the first that
finishes without blowing up is taken (the search column says how many larger ones blew up). Time per frame and per step are the
median of {plan.repeats} timed run(s) at that step (the search's own run is the first). The error column
is the same measure as above against RK4 at half its own largest stable step (RK4's row: its own
error at its largest stable step, against that). The larger grids are timed over fewer frames, so
their errors, over a shorter motion, are not comparable with the smaller grids'; their stability
search covers those frames only.

![Fig. 2](images/accuracy_fig2.png)
""")
    for n in sizes:
        text.append(f"**{n}x{n}** ({n * n} particles, {plan.fig2_frames[n]} frames):\n\n{fig2_table(fig2, searches, n)}\n")

    order_rows = []
    for m, s in slopes.items():
        rs = sorted(by(orders, method=m), key=lambda r: -r["dt"])
        implicit = [r["implicit_fraction"] for r in rs]
        local = [slope([a["dt"], b["dt"]], [a["position_error"], b["position_error"]]) for a, b in zip(rs, rs[1:])]
        order_rows.append(f"| {m} | " + ", ".join(f"{r['dt']:g}: {e(r['position_error'])}" for r in rs)
                          + f" | {pct(min(implicit))} to {pct(max(implicit))} | " + ", ".join(f"{x:.2f}" for x in local)
                          + f" | {s:.2f} |")
    sc = plan.order_scene
    text.append(f"""## Convergence orders

A smooth case: the pendulum with its compression stiffness set equal to the stretch stiffness
(`-hc_kc 400`), so the spring force has no kink at the rest length, {sc.duration:g} s, against
RK4 at {plan.order_reference_dt:g} s. Implicit solves to rtol 1e-12 (CG; for the hybrid CG with the SOR
preconditioner), so the solver's error stays below the step's. Slope: the least-squares slope of
log(error) against log(dt); local slopes: between neighbouring steps, largest first.

| method | dt (s): error | implicit particles | local slopes | slope |
|---|---|---|---|---|
{chr(10).join(order_rows)}

![orders](images/accuracy_orders.png)
""")
    text.append(verdicts(sweep, fig2, orders, slopes, scenes, sizes, plan))
    (out / "accuracy.md").write_text("\n".join(text))
