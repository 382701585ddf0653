"""The verdicts of docs/accuracy.md: each question answered from the rows of the study, the
answer's wording chosen by the numbers it quotes (so a rerun that measures otherwise says otherwise)."""
import math
from collections import defaultdict

from accuracy_runs import slope
from accuracy_tables import METHOD_ORDER, best_choice, by, e, equal_accuracy, finite, g, good, knobs

THEORY = {"explicit": 1, "implicit": 1, "hybrid": 1, "rk4": 4}


def omega_cells(sweep, scenes, plan):
    """{sweeps: {scene: {omega: error, inf when it blew up}}} at the SOR grid's step."""
    cells = defaultdict(dict)
    for sc in scenes:
        for k in plan.sweeps:
            errs = {}
            for w in plan.omegas:
                r = [r for r in by(sweep, scene=sc, method="hybrid+SOR sweeps", sweeps=k, omega=w) if r["dt"] == plan.sor_dt]
                if r:
                    errs[w] = r[0]["position_error"] if good(r[0]) else math.inf
            if errs:
                cells[k][sc] = errs
    return cells


def median(xs):
    xs = sorted(x for x in xs if finite(x))
    if not xs:
        return math.nan
    m = len(xs) // 2
    return xs[m] if len(xs) % 2 else (xs[m - 1] + xs[m]) / 2


def omega_verdict(sweep, scenes, plan):
    cells = omega_cells(sweep, scenes, plan)
    lo, hi = plan.omegas[0], plan.omegas[-1]
    total = larger = 0
    parts = []
    for k, per_scene in sorted(cells.items()):
        best = {sc: min(errs, key=errs.get) for sc, errs in per_scene.items()}
        ratio = median([errs[hi] / errs[lo] for errs in per_scene.values() if hi in errs and finite(errs.get(lo, math.nan))])
        blown = sum(1 for errs in per_scene.values() for w in errs if errs[w] == math.inf)
        total += len(best)
        larger += sum(1 for w in best.values() if w > lo)
        parts.append(f"{k} sweep{'s' if k > 1 else ''}: best omega " + ", ".join(f"{sc} {w:g}" for sc, w in best.items())
                     + f"; error at omega {hi:g} / at {lo:g}: median {g(ratio)}" + (f"; {blown} run(s) blew up" if blown else ""))
    if not total:
        return None
    answer = "Yes" if larger > 0.75 * total else "Partly" if larger > 0.25 * total else "No"
    return (f"**Does a larger omega give more accuracy per sweep?** {answer}: in {larger} of {total} (scene, sweeps) cells at "
            f"{plan.sor_dt:g} s the smallest error came at an omega above {lo:g}. By sweeps: " + "; ".join(parts) + ".")


def fig2_times(fig2, n):
    return {r["method"]: r for r in by(fig2, grid=n)}


def per_frame_verdict(fig2, sizes):
    parts, ratios = [], {}
    for n in sizes:
        t = fig2_times(fig2, n)
        if "rk4" not in t:
            continue
        cells = []
        for h in ("hybrid+SOR rtol", "hybrid+SOR sweeps"):
            if h in t:
                ratios[(n, h)] = t["rk4"]["ms_per_frame"] / t[h]["ms_per_frame"]
                cells.append(f"RK4 / {h} {g(ratios[(n, h)])}")
                if "explicit" in t:
                    cells.append(f"symplectic Euler / {h} {g(t['explicit']['ms_per_frame'] / t[h]['ms_per_frame'])}")
        parts.append(f"{n}x{n}: " + ", ".join(cells))
    if not parts:
        return None, ratios
    first = sizes[0]
    r_rtol, r_sweeps = ratios.get((first, "hybrid+SOR rtol"), math.nan), ratios.get((first, "hybrid+SOR sweeps"), math.nan)

    def word(r):
        return "beats" if r > 1.1 else "matches" if r >= 1 / 1.1 else "loses to"

    return (f"**Does the hybrid match or beat explicit per frame, each at its largest stable step (the paper's Fig. 2)?** "
            f"At {first}x{first} the hybrid with SOR to rtol 1e-6 {word(r_rtol)} RK4 and the hybrid with 4 sweeps "
            f"{word(r_sweeps)} it (time per frame of RK4 over the hybrid's; above 1 the hybrid is faster): "
            + "; ".join(parts) + "."), ratios


def growth_verdict(ratios, sizes):
    lines = []
    for h in ("hybrid+SOR rtol", "hybrid+SOR sweeps"):
        seq = [(n, ratios[(n, h)]) for n in sizes if (n, h) in ratios]
        if len(seq) < 2:
            continue
        grows = all(b[1] > a[1] for a, b in zip(seq, seq[1:]))
        net = seq[-1][1] > seq[0][1]
        lines.append(f"{h}: " + ", ".join(f"{g(r)} at {n}x{n}" for n, r in seq)
                     + (" (it grows at every size)" if grows else " (it grows overall, not at every size)" if net else " (it does not grow)"))
    if not lines:
        return None
    return "**Does the advantage grow with size?** RK4's time per frame over the hybrid's: " + "; ".join(lines) + "."


def accuracy_at_limit_verdict(fig2, sizes):
    """The paper claims its speed 'without sacrificing accuracy': the errors at the Fig. 2 steps."""
    parts = []
    for n in sizes:
        t = fig2_times(fig2, n)
        cells = [f"{m} {e(t[m]['position_error'])}" for m in METHOD_ORDER if m in t and m != "rk4"]
        if cells:
            parts.append(f"{n}x{n}: " + ", ".join(cells))
    if not parts:
        return None
    worst = max((r["position_error"] for r in fig2 if r["method"].startswith("hybrid") and finite(r["position_error"])), default=math.nan)
    return ("**At those steps, is accuracy kept?** The error of each method at its Fig. 2 step, against RK4 at its own "
            "largest stable step (RMS position error over the cloth's size): " + "; ".join(parts)
            + f". The largest stable step is a stability limit, not an accuracy target: the hybrid's largest error there is "
            f"{e(worst)}" + (", a visibly different motion" if worst > 0.05 else "") + ".")


def per_step_verdict(fig2, sizes):
    """Explicit steps are cheaper (the paper), and how a step's cost grows with particles."""
    parts = []
    for n in sizes:
        t = fig2_times(fig2, n)
        if "rk4" in t and "hybrid+SOR rtol" in t:
            parts.append(f"{n}x{n}: RK4 {g(t['rk4']['ms_per_step'])} ms, hybrid (rtol) {g(t['hybrid+SOR rtol']['ms_per_step'])} ms"
                         + (f", hybrid (4 sweeps) {g(t['hybrid+SOR sweeps']['ms_per_step'])} ms" if "hybrid+SOR sweeps" in t else ""))
    growth = []
    for m in METHOD_ORDER:
        rows = sorted(by(fig2, method=m), key=lambda r: r["grid"])
        if len(rows) >= 2:
            growth.append(f"{m} {slope([r['grid'] ** 2 for r in rows], [r['ms_per_step'] for r in rows]):.2f}")
    if not parts:
        return None
    return ("**Is an explicit step cheaper, and how does a step's cost grow?** Time per step at each method's Fig. 2 step: "
            + "; ".join(parts) + ". Slope of log(ms per step) against log(particles), 1 being linear: " + ", ".join(growth)
            + " (the implicit methods' step is at 0.02 s at every size here, where their iterations grow with the size).")


def equal_accuracy_verdict(sweep, scenes):
    parts = []
    for sc, (x, h) in equal_accuracy(sweep, scenes).items():
        if h:
            parts.append(f"{sc}: symplectic Euler at its largest stable {x['dt']:g} s has error {e(x['position_error'])} for "
                         f"{g(x['seconds_per_simulated_second'])} s per simulated s; the cheapest hybrid run as accurate, {h['method']} "
                         f"at {h['dt']:g} s ({knobs(h)}), takes {g(h['seconds_per_simulated_second'])} s "
                         f"(explicit / hybrid {g(x['seconds_per_simulated_second'] / h['seconds_per_simulated_second'])})")
        else:
            parts.append(f"{sc}: symplectic Euler at its largest stable {x['dt']:g} s has error {e(x['position_error'])}, and no hybrid run is as accurate")
    if not parts:
        return None
    return ("**And at equal accuracy** (not the paper's comparison): " + "; ".join(parts) + ".")


def best_method_verdict(sweep, scenes):
    wins = defaultdict(list)
    for sc in scenes:
        for tol, r in best_choice(by(sweep, scene=sc)).items():
            if r:
                wins[r["method"]].append(f"{sc} at error <= {tol:g}")
    never = [m for m in METHOD_ORDER if m not in wins and by(sweep, method=m)]
    return ("**Where is each method the best choice?** The cheapest run that meets an error bound (the table above): "
            + "; ".join(f"{m}: {', '.join(w)}" for m, w in wins.items())
            + (f". Never the cheapest at any bound: {', '.join(never)}" if never else "") + ".")


def orders_verdict(slopes, sweep, scenes):
    parts = []
    for m, s in slopes.items():
        theory = THEORY.get(m)
        parts.append(f"{m} {s:.2f} (theory {theory})")
    off = [m for m, s in slopes.items() if m in THEORY and abs(s - THEORY[m]) > 0.25 * THEORY[m]]
    scene_rk4 = []
    for sc in scenes:
        rows = [r for r in by(sweep, scene=sc, method="rk4") if good(r) and r["position_error"] > 0]
        if len(rows) >= 2:
            scene_rk4.append(f"{sc} {slope([r['dt'] for r in rows], [r['position_error'] for r in rows]):.2f}")
    text = "**Convergence orders** on the smooth case: " + ", ".join(parts) + "."
    text += (" Each is within a quarter of its theoretical order." if not off else
             f" Off by more than a quarter: {', '.join(off)}.")
    if scene_rk4:
        text += (" In the study's scenes, whose structural springs switch from k_s to the ten times stiffer k_c at the rest "
                 "length (a kink in the force, so its derivative jumps), RK4's slope over its stable sweep steps is "
                 + ", ".join(scene_rk4) + ": a method of order 4 needs a smooth right-hand side, and each time a spring "
                 "crosses its rest length inside a step the step's error is of lower order.")
    return text


def verdicts(sweep, fig2, slopes, scenes, sizes, plan):
    lines = ["## Verdicts", ""]
    per_frame, ratios = per_frame_verdict(fig2, sizes)
    for text in (omega_verdict(sweep, scenes, plan), per_frame, growth_verdict(ratios, sizes),
                 accuracy_at_limit_verdict(fig2, sizes), per_step_verdict(fig2, sizes),
                 equal_accuracy_verdict(sweep, scenes), best_method_verdict(sweep, scenes), orders_verdict(slopes, sweep, scenes)):
        if text:
            lines.append(f"- {text}")
    return "\n".join(lines) + "\n"
