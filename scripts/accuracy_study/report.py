"""docs/accuracy.md and its plots from the rows of study.py (or of its CSV): every
number on the page is computed here or in the modules it calls, none typed by hand."""
import math
from collections import defaultdict

from hycloth.accuracy import BLOWUP_FACTOR, FRAME, slope

from .plots import plot_fig2, plot_omega, plot_orders, plot_pareto
from .tables import (COST_FACTOR, ERROR_FACTOR, adaptive_rows, adaptive_table, best_choice_table, by, e, fig2_table, good, method_summary,
                     omega_table, pareto, pct, rank_pairs, ranks_table, reference_table, run_table, step)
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
        return f"at least {worst:.3g} in every scene, so the reference's own error does not touch the errors reported."
    return (f"only {worst:.2g} in the worst scene: there the smallest errors reported are within an order of magnitude "
            "of the reference's own change and should be read as upper bounds.")


def steps_text(dts):
    return ", ".join(step(d) for d in dts)


def configurations(plan):
    """The bullets that say which configurations ran on each set of scenes, from the plan."""
    bullets = []
    for scene_set in plan.sets:
        s = scene_set
        frame = s.scenes[0].frame
        parts = [f"`explicit` (symplectic Euler) and `rk4` at steps {steps_text(s.explicit_dts)} and {steps_text(s.rk4_dts)} s, "
                 "up to the first that blows up"]
        if s.implicit_dts:
            parts.append(f"`implicit` + CG (Jacobi, every step: `-hc_solver ksp`) at `-ksp_rtol` {', '.join(f'{r:g}' for r in s.cg_rtols)} "
                         f"and steps {steps_text(s.implicit_dts)} s")
        if s.sor_dt:
            parts.append(f"`hybrid` + Richardson/SOR with a fixed number of sweeps (`-ksp_norm_type none -ksp_max_it k`, "
                         f"`-pc_sor_omega w`; the paper's step, `-hc_newton_its 1`, and SOR every step, `-hc_solver ksp`) "
                         f"for k in {s.sweeps} and w in {s.omegas} at {step(s.sor_dt)} s"
                         + (f", and k in {s.side_sweeps}, w in {s.side_omegas} at {steps_text(s.side_dts)} s" if s.side_dts else ""))
        if s.solved_dts:
            parts.append("`hybrid` + SOR to `-ksp_rtol 1e-6` (the paper's step and solver as they are: no CG fallback, "
                         "`-hc_ksp_fallback none`, no policy, no Newton iterations) "
                         f"and `hybrid` + CG (symmetric SOR preconditioner, rtol 1e-6) at {steps_text(s.solved_dts)} s")
        for m, dts in s.default_dts.items():
            parts.append(f"`{m}` with its defaults at {steps_text(dts)} s")
        names = ", ".join(sc.name for sc in s.scenes)
        bullets.append(f"- **Configurations on {names}** (a frame every {step(frame)} s): " + "; ".join(parts) + ".")
    bullets.append("- **Defaults**: an integrator's defaults (the methods named by the integrator alone, and the adaptive runs) are "
                   "its KSP (CG + Jacobi for implicit and bdf2, Richardson + SOR for hybrid and hybrid_bdf2, rtol 1e-6) under the "
                   "solver policy (`-hc_solver auto`: stiff steps go to a sparse Cholesky solve), and the default step, iterated "
                   "by Newton where the paper's single linearisation gains energy (`-hc_newton_its 20`).")
    bullets.append(f"- **Adaptive runs** (every scene): {', '.join(f'`{m}`' for m in plan.adapt_integrators)} with `-hc_adapt_tol` "
                   f"{', '.join(f'{t:g}' for t in plan.adapt_tols)} (the first-order implicit and hybrid down to "
                   f"{plan.first_order_min_tol:g} only: below it they take about 1e5 substeps per simulated second) and `-hc_dt` "
                   "the scene's frame interval, the largest substep: the controller (PETSc's TSAdaptBasic rule) chooses every "
                   "substep below it so that each one's estimated local error in position (RMS over the free particles) stays "
                   "below tol times the cloth's size per simulated second (a substep of h: tol L h / 1 s); the cost counts the "
                   "rejected substeps too. A run over 10 s is timed once. Their methods are named `<integrator> adaptive`; the CSV has `tol`, `substeps` and "
                   "`rejected_substeps` (over the run), `dt_min`, `dt_max` and `error_estimate` (the largest accepted local estimate, "
                   "over the size).")
    more = sorted({n for s in plan.sets for n in s.ranks if n > 1})
    if more:
        many = [sc.name for s in plan.sets if len(s.ranks) > 1 for sc in s.scenes]
        fewer = [f"`{m}` at {steps_text(dts)} s" for s in plan.sets if len(s.ranks) > 1 and s.ranks_dts for m, dts in s.ranks_dts.items()]
        bullets.append(f"- **Ranks**: on {', '.join(many)} explicit, rk4, the integrators' defaults"
                       + (f" ({', '.join(fewer)})" if fewer else "") + " and the adaptive runs run "
                       f"again on {', '.join(str(n) for n in more)} ranks (`mpiexec`; study `ranks` in the CSV, its `ranks` column), "
                       "measured against the same 1-rank reference; every other run is 1 rank, started without mpiexec.")
    return "\n".join(bullets)


def write(out, rows, plan, command, mode):
    references, searches = references_of(rows), searches_of(rows)
    minutes = max(r["elapsed_minutes"] for r in rows)
    large = [r for r in rows if r.get("grid") == 128]
    large_minutes = (max(r["elapsed_minutes"] for r in large) - max(r["elapsed_minutes"] for r in rows if r.get("grid") == 64)
                     if large and any(r.get("grid") == 64 for r in rows) else 0)
    images = out / "images"
    images.mkdir(parents=True, exist_ok=True)
    sweep = [r for r in rows if r["study"] == "sweep"]
    more = [r for r in rows if r["study"] == "ranks"]
    fig2 = [r for r in rows if r["study"] == "fig2"]
    orders = [r for r in rows if r["study"] == "order"]
    slopes = slopes_of(orders)
    scenes = [s.name for s in plan.scenes]
    paper_scenes = [s.name for s in plan.paper.scenes]
    stiff_scenes = [s.name for s in plan.stiff.scenes]
    sizes = plan.fig2_sizes
    plot_pareto(sweep, scenes, references, images / "accuracy_pareto.png")
    plot_omega(sweep, paper_scenes, plan.paper, images / "accuracy_omega.png")
    plot_fig2(fig2, images / "accuracy_fig2.png")
    plot_orders(orders, slopes, images / "accuracy_orders.png")

    durations = ", ".join(f"{s.name} {s.duration:g} s ({s.frames()} frames of {step(s.frame)} s)" for s in plan.scenes)
    stiff_files = ", ".join(f"{s.name} (`{s.yaml}`{' ' + ' '.join(str(a) for a in s.overrides) if s.overrides else ''})"
                            for s in plan.stiff.scenes)
    stiff_text = (f" The stiff scenes, {stiff_files}, are cloth with k_s = k_c = 1e3 N/m (the stiff drape 32x32 in its file; the "
                  "stiff flag the paper's flag with that stiffness) at an animation's frame, 1/30 s, the step their files take."
                  if stiff_files else "")
    text = [f"""# What accuracy costs in time

Made by `{command}` ({mode} set, {minutes:.1f} minutes, {len(rows)} runs{f"; the 128x128 part, which only `--large` runs, took {large_minutes:.1f} of them" if large else ""})
on this machine (2 cores, shared with other work while it ran): do not edit by hand. Every number and figure here comes from
`docs/accuracy.csv`, one row per run.

**In short.** {reading(sweep, more, fig2, scenes, stiff_scenes, sizes)} The verdicts at the end answer the
issue's questions, each with its numbers.

## How it is measured

- **Runs**: one at a time (sequential), `build/hycloth` with the scene file and the configuration's options, on 1 MPI
  rank but where the ranks say otherwise. Scenes and simulated time: {durations}.{stiff_text} Every step used on a
  scene divides its frame interval, so all runs of a scene have frames at the same times.
- **Error**: the RMS over particles and frames (the initial frame left out) of the distance
  between a run's positions and the reference's at the same time, divided by the cloth's size
  (the diagonal of its rest shape's bounding box). The **energy error** is the RMS over frames of
  the difference of total energy (kinetic + potential) from the reference's, divided by
  m_total g size.
- **Cost**: the sum of the steps' `wall_seconds` from `/stats` (set-up and output left out; rank 0's on 2 ranks), the
  median of {plan.repeats} run(s) of the same configuration; then per simulated second, per frame and
  per step. **Implicit** is the mean share of free particles in the implicit system, **KSP its**
  the mean iterations per step. **Stable**: the run finished every step; a run stopped by
  hycloth's blow-up checks counts as unstable and is kept in the CSV. The kinetic check runs with
  `-hc_blowup_factor {BLOWUP_FACTOR:g}`: a kinetic energy above {BLOWUP_FACTOR:g} x m_total g size stops the run. The
  references' kinetic energy peaks at {reference_peaks(rows)} of that scale (the CSV's
  `kinetic_peak`); the default factor, 10, lets explicit runs near their limit whose energy has
  grown several-fold pass as stable. The total-energy check (`-hc_blowup_energy_factor`, its default) stops a run
  whose energy rises beyond the work done on the cloth. Non-converged solves go on (`-hc_ksp_fail warn`); the CSV
  counts them (`ksp_failures`).
{configurations(plan)}

## The reference and its convergence

The reference is RK4 at a step far below any other run's. The check is RK4 at twice that step,
measured against the reference: what halving the step changes (for a method of order p the
reference's own error is about that change over 2^p - 1). The ratio is the smallest error of the
sweep over that change: {reference_verdict(sweep, references, scenes)}

{reference_table(sweep, references, scenes)}

## Error against time

One curve per method: the runs of that method no other run of it beats on both cost and error
(its Pareto front); the faint points are all its stable runs (1 rank). The dotted line is the
reference's own change when its step is halved.

![Pareto plots](images/accuracy_pareto.png)

### The cheapest way to a given accuracy

The cheapest stable run on 1 rank (wall seconds per simulated second), fixed-step or adaptive, whose error is at
most the bound; "none" when no run reaches it.

{best_choice_table(sweep, scenes)}

## Error-controlled substeps

Each adaptive run (`-hc_adapt_tol tol`) beside the cheapest stable fixed-step run of any method on as many ranks
whose error is at most the adaptive run's. **error / tol** is how far the error over the run is from the tolerance
asked for; the **largest local estimate / tol** is what the controller holds below 1 (each accepted substep's own
estimate); **substeps (rejected)** are over the whole run. Issue 16's target: an error within {ERROR_FACTOR}x of the
tolerance (either way) at a cost within {COST_FACTOR}x of that fixed-step run ("target": met, or which part missed;
with no fixed-step run as accurate, the cost part is met).
"""]
    for sc in scenes:
        if adaptive_rows(sweep + more, sc):
            text.append(f"**{sc}**:\n\n{adaptive_table(sweep + more, sc)}\n")
    if more:
        text.append("""## 1 and 2 ranks on the stiff scenes

Each configuration the stiff scenes ran on more than one rank, beside its 1-rank run: cost per simulated second
(rank 0's step times), the speed-up, and the error of each against the same 1-rank reference (results do not
depend on the ranks but to solver tolerance).
""")
        for sc in stiff_scenes:
            if rank_pairs(sweep, more, sc):
                text.append(f"**{sc}**:\n\n{ranks_table(sweep, more, sc)}\n")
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

The hybrid with k fixed SOR sweeps per step at {plan.paper.sor_dt:g} s, error against the number of sweeps for
each omega; the dashed line is the same step with the solve taken to rtol 1e-6. A sweep costs the
same whatever omega, so a smaller error at the same k is more accuracy per sweep. (The stiff scenes have no
such grid: there the solver policy gives the stiff steps to its stiff KSP whatever the sweeps.)

![omega](images/accuracy_omega.png)
""")
    for sc in paper_scenes:
        text.append(f"**{sc}** (error):\n\n{omega_table(sweep, sc, plan.paper)}\n")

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
RK4 at {plan.order_reference_dt:g} s. Implicit solves to rtol 1e-12 (CG; for hybrid and hybrid_bdf2 CG with the SOR
preconditioner), so the solver's error stays below the step's. Slope: the least-squares slope of
log(error) against log(dt); local slopes: between neighbouring steps, largest first.

| method | dt (s): error | implicit particles | local slopes | slope |
|---|---|---|---|---|
{chr(10).join(order_rows)}

![orders](images/accuracy_orders.png)
""")
    text.append(verdicts(sweep, more, fig2, orders, slopes, scenes, sizes, plan))
    (out / "accuracy.md").write_text("\n".join(text))
