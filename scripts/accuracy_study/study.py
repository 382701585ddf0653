"""What accuracy costs in time: every integrator and linear solver of hycloth, at fixed steps and
with error-controlled substeps, on the paper's scenes and two stiff ones, measured against a
converged reference (error) and by the clock (cost). A benchmark, not a test.

Three studies, one run at a time:
  sweep   per scene, a reference (RK4 at a tiny step, its convergence checked by doubling the
          step) and a sweep of configurations on 1 MPI rank: error, cost, implicit fraction,
          iterations, substeps, stable; on the stiff scenes (study "ranks") explicit, rk4, every
          integrator's defaults and the adaptive runs again on 2 ranks
  fig2    the paper's Fig. 2: the pendulum (100 frames at 10x10, fewer on the larger grids), each
          method at its largest stable step (found by search), at 10x10, 32x32, 64x64 (--large: 128x128)
  orders  error against step on a smooth case: the measured convergence orders
Writes docs/accuracy.csv (every run), docs/accuracy.md and its plots docs/images/accuracy_*.png.
"""
import argparse
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

from hycloth.accuracy import (FIG2_METHODS, FRAME, OWN_KSP, REPO, Config, Scene, adaptive_configs, default_configs, default_plan,
                              energy_error, more_repeats, position_error, quick_plan, run, snapshot_build, sweep_configs, tiny_plan)

from . import report

STARTED = time.time()


def row(study, scene_, config, result, reference=None):
    """One CSV row: the configuration, its error against the reference and its cost."""
    r = {"study": study, "scene": scene_.name, "method": config.method, "integrator": config.integrator, "dt": config.dt,
         "sweeps": config.params.get("sweeps", ""), "omega": config.params.get("omega", ""),
         "rtol": config.params.get("rtol", ""), "tol": config.params.get("tol", ""), "ranks": config.ranks,
         "frame_interval": scene_.frame, "label": config.label(), "stable": int(result.ok),
         "message": result.message, "steps": result.steps, "steps_done": result.steps_done,
         "particles": result.positions.shape[1] if result.positions.ndim == 3 else "",
         "position_error": position_error(result, reference) if reference is not None else math.nan,
         "energy_error": energy_error(result, reference) if reference is not None else math.nan,
         "repeats": len(result.walls), "wall_seconds": result.wall,
         "seconds_per_simulated_second": result.per_simulated_second() if result.ok else math.nan,
         "ms_per_frame": 1e3 * result.per_frame() if result.ok else math.nan,
         "ms_per_step": 1e3 * result.per_step() if result.ok else math.nan,
         "implicit_fraction": result.implicit_fraction, "ksp_iterations": result.ksp_iterations,
         "ksp_failures": result.ksp_failures, "kinetic_peak": result.kinetic_peak,
         "substeps": result.substeps, "rejected_substeps": result.rejected_substeps, "dt_min": result.dt_min, "dt_max": result.dt_max,
         "error_estimate": result.error_estimate,
         "elapsed_minutes": (time.time() - STARTED) / 60}
    err = r["position_error"]
    adaptive = f"  substeps {result.substeps} (+{result.rejected_substeps} rejected)" if r["tol"] != "" else ""
    print(f"  {scene_.name:16} {config.label():48} {'ok  ' if result.ok else 'FAIL'} "
          f"err {err:9.3e}  {r['ms_per_frame']:9.3f} ms/frame  its {result.ksp_iterations:6.1f}{adaptive}"
          + ("" if result.ok else f"  ({result.message[:70]})"), flush=True)
    return r


def up_to_stability(study, scene_, integrator, dts, ranks, work, plan, reference):
    """An explicit method at growing steps, up to and including the first that blows up."""
    rows = []
    for dt in dts:
        config = Config(integrator, integrator, dt, ranks=ranks)
        result = run(scene_, config, work, plan.repeats)
        rows.append(row(study, scene_, config, result, reference))
        if not result.ok:
            break
    return rows


def sweep_study(plan, work):
    """Per scene the reference, its check and the sweep: on 1 rank (study "sweep") every
    configuration, on each further rank count of its set (study "ranks") explicit, rk4, the
    integrators' defaults and the adaptive runs, all against the same 1-rank reference."""
    rows = []
    for scene_set in plan.sets:
        for sc in scene_set.scenes:
            print(f"{sc.name}: reference and its check", flush=True)
            reference = run(sc, Config("reference", "rk4", scene_set.reference_dt), work)
            check = run(sc, Config("reference check", "rk4", 2 * scene_set.reference_dt), work)
            if not (reference.ok and check.ok):
                raise SystemExit(f"{sc.name}: the reference run failed: {reference.message or check.message}")
            rows.append(row("reference", sc, Config("reference", "rk4", scene_set.reference_dt), reference, reference))
            rows.append(row("reference", sc, Config("reference check", "rk4", 2 * scene_set.reference_dt), check, reference))
            for ranks in scene_set.ranks:
                study = "sweep" if ranks == 1 else "ranks"
                rows += up_to_stability(study, sc, "explicit", scene_set.explicit_dts, ranks, work, plan, reference)
                rows += up_to_stability(study, sc, "rk4", scene_set.rk4_dts, ranks, work, plan, reference)
                configs = ((sweep_configs(scene_set) if ranks == 1 else []) + default_configs(scene_set, ranks)
                           + adaptive_configs(plan, sc, ranks))
                for config in configs:
                    rows.append(row(study, sc, config, run(sc, config, work, plan.repeats), reference))
    return rows


def largest_stable(sc, method, work, repeats, candidate_dts, n):
    """The largest candidate step at which `method` runs the whole scene without blowing up:
    candidates are tried from the largest (one step per frame) down, one run each (a row of
    study "fig2 search" each). Returns (its timed result, its config, the search's rows)."""
    tried = []
    for dt in candidate_dts:
        config = Config(method.method, method.integrator, dt, method.solver, method.params)
        result = run(sc, config, work, 1)
        tried.append(dict(row("fig2 search", sc, config, result), grid=n))
        if result.ok:  # the search's run is the first timed one
            return more_repeats(result, sc, config, work, repeats - 1), config, tried
    raise SystemExit(f"{sc.name}: {method.method} blew up at every candidate step")


def fig2_study(plan, work):
    rows = []
    for n in plan.fig2_sizes:
        sc = Scene(f"pendulum_{n}x{n}", "meshes/pendulum.yaml", plan.fig2_frames[n] * FRAME, ["-hc_nx", n, "-hc_ny", n])
        print(f"Fig. 2 at {n}x{n}, {plan.fig2_frames[n]} frames", flush=True)
        found = {}
        for method in FIG2_METHODS:
            found[method.method] = largest_stable(sc, method, work, plan.repeats, plan.candidate_dts, n)
            rows += found[method.method][2]
        # the errors against RK4 at half its own largest stable step: more accurate than any run here
        rk4_config = found["rk4"][1]
        half = Config("reference", "rk4", rk4_config.dt / 2)
        reference = run(sc, half, work)
        rows.append(dict(row("fig2 reference", sc, half, reference, reference), grid=n))
        for name, (result, config, tried) in found.items():
            rows.append(dict(row("fig2", sc, config, result, reference), grid=n, frames=plan.fig2_frames[n]))
    return rows


def orders_study(plan, work):
    sc = plan.order_scene
    print(f"convergence orders on {sc.name}", flush=True)
    reference = run(sc, Config("reference", "rk4", plan.order_reference_dt), work)
    solver = {"implicit": OWN_KSP + ["-ksp_rtol", 1e-12], "hybrid": ["-ksp_type", "cg", "-ksp_rtol", 1e-12],
              "bdf2": OWN_KSP + ["-ksp_rtol", 1e-12], "hybrid_bdf2": ["-ksp_type", "cg", "-ksp_rtol", 1e-12]}
    rows = []
    for integrator, dts in plan.order_dts.items():
        for dt in dts:
            config = Config(integrator, integrator, dt, solver.get(integrator, []))
            rows.append(row("order", sc, config, run(sc, config, work), reference))
    return rows


def read_csv(path):
    """The rows of a CSV written by write_csv, numbers as numbers."""
    def value(text):
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text
    with open(path, newline="") as f:
        return [{k: value(v) for k, v in r.items()} for r in csv.DictReader(f)]


def write_csv(rows, path):
    names = []
    for r in rows:
        names += [k for k in r if k not in names]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=names)
        w.writeheader()
        w.writerows(rows)


def main(argv=None):
    p = argparse.ArgumentParser(prog="scripts/accuracy", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a short version (three scenes, fewer runs, 1 repeat): a few minutes")
    p.add_argument("--tiny", action="store_true", help="a few seconds on 5x5 cloths: the test suite's check of the machinery")
    p.add_argument("--large", action="store_true", help="Fig. 2 at 128x128 too (10 frames; about 8 minutes more)")
    p.add_argument("--repeats", type=int, default=0, help="timed runs per configuration (median; default 3, --quick 1)")
    p.add_argument("--report-only", action="store_true", help="no runs: the page and plots again from the CSV in --out")
    p.add_argument("--out", type=Path, default=REPO / "docs", help="where the CSV, the page and its images go (default docs/)")
    args = p.parse_args(argv)
    plan = tiny_plan(args) if args.tiny else quick_plan(args) if args.quick else default_plan(args)
    mode = "--tiny" if args.tiny else "--quick" if args.quick else "--large" if args.large else "default"
    command = " ".join(["scripts/accuracy"] + (sys.argv[1:] if argv is None else list(argv)))
    csv_path = args.out / "accuracy.csv"
    if args.report_only:
        rows = read_csv(csv_path)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            snapshot_build(work / "bin")
            rows = sweep_study(plan, work) + fig2_study(plan, work) + orders_study(plan, work)
        args.out.mkdir(parents=True, exist_ok=True)
        write_csv(rows, csv_path)
    report.write(args.out, rows, plan, command=command.replace(" --report-only", ""), mode=mode)
    print(f"wrote {csv_path} ({len(rows)} runs) and {args.out / 'accuracy.md'}; "
          f"the runs took {max(r['elapsed_minutes'] for r in rows):.1f} minutes")


if __name__ == "__main__":
    main()
