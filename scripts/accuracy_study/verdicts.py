"""The verdicts of docs/accuracy.md: each question answered from the rows of the study, the
answer's wording chosen by the numbers it quotes (so a rerun that measures otherwise says otherwise)."""
import math
from collections import defaultdict

from hycloth.accuracy import slope

from .tables import (COST_FACTOR, ERROR_FACTOR, METHOD_ORDER, TOLERANCES, adaptive_rows, adaptive_target, against_fixed, best_choice, by,
                     cheapest, cost, e, equal_accuracy, finite, g, good, is_adaptive, knobs, pct, ranks_of, short, step)

THEORY = {"explicit": 1, "implicit": 1, "hybrid": 1, "rk4": 4, "bdf2": 2, "hybrid_bdf2": 2}
# issue 16's target for the stiff drape: at errors of at most STIFF_BOUND some implicit or hybrid
# configuration is at least STIFF_FACTOR times cheaper than both explicit methods
STIFF_BOUND = 1e-2
STIFF_FACTOR = 3
EXPLICIT = ("explicit", "rk4")  # the integrators with no solve


def span(values, digits=2):
    values = [v for v in values if finite(v)]
    return f"{g(min(values), digits)} to {g(max(values), digits)}" if values else "-"


def omega_cells(sweep, scenes, scene_set):
    """{sweeps: {scene: {omega: error, inf when it blew up}}} at the SOR grid's step."""
    cells = defaultdict(dict)
    for sc in scenes:
        for k in scene_set.sweeps:
            errs = {}
            for w in scene_set.omegas:
                r = [r for r in by(sweep, scene=sc, method="hybrid+SOR sweeps", sweeps=k, omega=w) if r["dt"] == scene_set.sor_dt]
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


def omega_verdict(sweep, scenes, scene_set):
    """Per number of sweeps: which omega gave the smallest error in each scene, how much better
    than omega 1 it was, and how many larger omegas blew up."""
    cells = omega_cells(sweep, scenes, scene_set)
    if not cells:
        return None
    lo = scene_set.omegas[0]
    total = larger = 0
    parts, larger_from = [], None
    for k, per_scene in sorted(cells.items()):
        best = {sc: min(errs, key=errs.get) for sc, errs in per_scene.items()}
        gain = median([errs[best[sc]] / errs[lo] for sc, errs in per_scene.items() if finite(errs.get(lo, math.nan))])
        blown = sorted({w for errs in per_scene.values() for w in errs if errs[w] == math.inf})
        wins = sum(1 for w in best.values() if w > lo)
        total += len(best)
        larger += wins
        if wins > len(best) / 2:
            larger_from = larger_from or k
        else:
            larger_from = None
        parts.append(f"{k} sweep{'s' if k > 1 else ''}: best omega " + ", ".join(f"{sc} {w:g}" for sc, w in best.items())
                     + f" (best error / error at omega {lo:g}: median {g(gain)})"
                     + (f", blew up at omega {', '.join(f'{w:g}' for w in blown)} in some scene" if blown else ""))
    if not total:
        return None
    if larger_from == min(cells):
        answer = "Yes"
    elif larger_from:
        answer = f"Yes from {larger_from} sweeps up; with fewer, omega {lo:g} is best"
    else:
        answer = "No"
    return (f"**Does a larger omega give more accuracy per sweep?** {answer} (in {larger} of {total} (scene, sweeps) cells at "
            f"{scene_set.sor_dt:g} s the smallest error came at an omega above {lo:g}; a sweep costs the same whatever omega). By sweeps: "
            + "; ".join(parts) + ".")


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
        cells = [f"{m} {e(t[m]['position_error'])}" for m in METHOD_ORDER if m in t]
        if cells:
            parts.append(f"{n}x{n}: " + ", ".join(cells))
    if not parts:
        return None
    worst = max((r["position_error"] for r in fig2 if r["method"].startswith("hybrid") and finite(r["position_error"])), default=math.nan)
    return ("**At those steps, is accuracy kept?** (The paper concludes that its method is faster \"without sacrificing "
            "accuracy\".) The error of each method at its Fig. 2 step, against RK4 at half its own largest stable step "
            "(RMS position error over the cloth's size): " + "; ".join(parts)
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
    cheaper = [fig2_times(fig2, n)["hybrid+SOR sweeps"]["ms_per_step"] / fig2_times(fig2, n)["rk4"]["ms_per_step"]
               for n in sizes if {"rk4", "hybrid+SOR sweeps"} <= set(fig2_times(fig2, n))]
    answer = (f"Yes: an RK4 step costs {g(1 / max(cheaper), 2)} to {g(1 / min(cheaper), 2)} of a 4-sweep hybrid step"
              if cheaper and min(cheaper) > 1 else "Not always")
    return (f"**Is an explicit step cheaper, and how does a step's cost grow?** {answer}. Time per step at each method's Fig. 2 step: "
            + "; ".join(parts) + ". Slope of log(ms per step) against log(particles), 1 being linear: " + ", ".join(growth)
            + " (the implicit methods' step is at 0.02 s at every size here; to rtol 1e-6 their iterations grow with the size, "
            "and SOR's are capped at 2000, which holds its slope down).")


def equal_accuracy_verdict(sweep, scenes):
    parts = []
    for sc, (x, h) in equal_accuracy(sweep, scenes).items():
        if h:
            parts.append(f"{sc}: symplectic Euler at its largest stable {step(x['dt'])} s has error {e(x['position_error'])} for "
                         f"{g(x['seconds_per_simulated_second'])} s per simulated s; the cheapest hybrid run as accurate, {h['method']} "
                         f"at {step(h['dt'])} s ({knobs(h)}), takes {g(h['seconds_per_simulated_second'])} s "
                         f"(explicit / hybrid {g(x['seconds_per_simulated_second'] / h['seconds_per_simulated_second'])})")
        else:
            parts.append(f"{sc}: symplectic Euler at its largest stable {step(x['dt'])} s has error {e(x['position_error'])}, and no hybrid run is as accurate")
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


def orders_verdict(slopes, orders):
    parts = [f"{m} {s:.2f} (theory {THEORY.get(m)})" for m, s in slopes.items()]
    text = "**Convergence orders** on the smooth case: " + ", ".join(parts) + "."
    off = [m for m, s in slopes.items() if m in THEORY and abs(s - THEORY[m]) > 0.25 * THEORY[m]]
    text += f" Off by more than a quarter of its order: {', '.join(off)}." if off else " Each is within a quarter of its order."
    for m in slopes:
        rs = sorted((r for r in by(orders, method=m) if good(r)), key=lambda r: -r["dt"])
        local = [slope([a["dt"], b["dt"]], [a["position_error"], b["position_error"]]) for a, b in zip(rs, rs[1:])]
        if m not in THEORY or len(local) < 2 or abs(local[0] - THEORY[m]) <= 0.15 * THEORY[m]:
            continue
        approaching = abs(local[-1] - THEORY[m]) < abs(local[0] - THEORY[m])
        text += (f" {m}'s local slope goes {', '.join(f'{x:.2f}' for x in local)} as the step falls from "
                 f"{rs[0]['dt']:g} to {rs[-1]['dt']:g} s"
                 + (": towards its order, so the larger steps are not yet in the asymptotic range"
                    + (" (backward Euler damps the cloth's fast spring modes instead of following them while the step is not "
                       "small against their period, an error that shrinks in proportion to h only once it is)" if m == "implicit" else
                       f" (its implicit share goes {', '.join(pct(r['implicit_fraction']) for r in rs)}: it changes method along the way)"
                       if m in ("hybrid", "hybrid_bdf2") else "")
                    if approaching else ": it does not approach its order here") + ".")
    return text


def claims_verdict(fig2, sizes, frame_ratios, omega_text):
    """The paper's claims, one by one, against the numbers of the verdicts above."""
    solved = [frame_ratios[(n, "hybrid+SOR rtol")] for n in sizes if (n, "hybrid+SOR rtol") in frame_ratios]
    fast = [frame_ratios[(n, "hybrid+SOR sweeps")] for n in sizes if (n, "hybrid+SOR sweeps") in frame_ratios]
    fast_err = [fig2_times(fig2, n)["hybrid+SOR sweeps"]["position_error"] for n in sizes if "hybrid+SOR sweeps" in fig2_times(fig2, n)]
    rk4_err = [fig2_times(fig2, n)["rk4"]["position_error"] for n in sizes if "rk4" in fig2_times(fig2, n)]
    said = []
    if solved and max(solved) < 1:
        said.append(f"\"the hybrid matches or beats explicit per frame\" holds only with a few fixed sweeps: with its solve "
                    f"converged (SOR to rtol 1e-6, which at 0.02 s mostly hits its 2000-iteration cap) it runs at {span(solved)} "
                    "of RK4's speed per frame")
    if fast and fast_err:
        said.append(f"\"without sacrificing accuracy\" does not hold at the steps that make it fast: the 4-sweep hybrid is "
                    f"{span(fast)} times faster per frame than RK4 with an error of {span(fast_err)} of the cloth's size, "
                    f"against RK4's {span(rk4_err)}")
    if omega_text and not omega_text.startswith("**Does a larger omega give more accuracy per sweep?** Yes ("):
        said.append("\"a larger omega gives higher accuracy for the same work\" holds only with enough sweeps: at one "
                    "sweep every omega above 1 blew up somewhere")
    if not said:
        return None
    return "**Where the paper's claims do not hold here**: " + "; ".join(said) + "."


def who(r):
    """An adaptive run's integrator and ranks, for a list."""
    return r["method"].removesuffix(" adaptive") + (f" on {ranks_of(r)} ranks" if ranks_of(r) > 1 else "")


def adaptive_cells(rows, scenes):
    """{(scene, tol): [(run, cheapest fixed run as accurate, error / tol, cost / its cost, error met, cost met)]}."""
    cells = {}
    for sc in scenes:
        for r in adaptive_rows(rows, sc):
            f, ratio_error, ratio_cost = against_fixed(rows, r)
            cells.setdefault((sc, r["tol"]), []).append((r, f, ratio_error, ratio_cost, *adaptive_target(r, ratio_error, ratio_cost, f)))
    return cells


def adaptive_verdict(rows, scenes):
    """Issue 16's first target, per scene and tolerance: (the verdict, a sentence for the opening)."""
    cells = adaptive_cells(rows, scenes)
    if not cells:
        return None, None
    runs = [c for cell in cells.values() for c in cell]
    met_cells = [key for key, cell in cells.items() if any(eo and co for *_, eo, co in cell)]
    both = sum(1 for *_, eo, co in runs if eo and co)
    error_ok = sum(1 for *_, eo, _ in runs if eo)
    cost_ok = sum(1 for *_, co in runs if co)
    above = [re for _, _, re, *_ in runs if finite(re) and re > ERROR_FACTOR]
    below = [re for _, _, re, *_ in runs if finite(re) and re < 1 / ERROR_FACTOR]
    failed = [r for r, *_ in runs if not good(r)]
    estimates = [r.get("error_estimate", math.nan) / r["tol"] for r, *_ in runs if good(r)]
    per_scene = []
    for sc in scenes:
        parts = []
        for (s, tol), cell in cells.items():
            if s != sc:
                continue
            meeting = [who(r) for r, *_, eo, co in cell if eo and co]
            parts.append(f"tol {tol:g}: " + (f"met by {', '.join(meeting)}" if meeting else "not met")
                         + f" (error / tol {span([c[2] for c in cell])}, cost / the fixed run's {span([c[3] for c in cell])}"
                         + (f", {sum(1 for c in cell if not good(c[0]))} failed" if any(not good(c[0]) for c in cell) else "") + ")")
        if parts:
            per_scene.append(f"{sc}: " + "; ".join(parts))
    everywhere = len(met_cells) == len(cells)
    answer = ("Met: in every scene and at every tolerance some adaptive run meets both parts" if everywhere else
              f"Not met: in {len(cells) - len(met_cells)} of {len(cells)} (scene, tolerance) cells no adaptive run meets both parts")
    text = (f"**Issue 16: do adaptive runs reach an error within {ERROR_FACTOR}x of the tolerance asked for, at a cost within "
            f"{COST_FACTOR}x of the cheapest fixed-step run that reaches the same error, in every scene?** {answer}. "
            f"Of the {len(runs)} adaptive runs, {error_ok} are within {ERROR_FACTOR}x of their tolerance either way ({len(above)} above "
            f"{ERROR_FACTOR} tol" + (f", at {span(above)} times tol" if above else "") + f"; {len(below)} below tol/{ERROR_FACTOR}), {cost_ok} cost at most "
            f"{COST_FACTOR}x the cheapest fixed-step run on as many ranks that is as accurate (or no fixed-step run is), and "
            f"{both} meet both" + (f"; {len(failed)} failed ({', '.join(sorted({short(r) for r in failed}))})" if failed else "")
            + f". What the controller holds is each substep's estimated local error: its largest over a run is {span(estimates)} "
            "times tol, while the error over the run, the measure here, adds up the local errors of every substep and "
            "how the motion carries them. Per scene and tolerance (the runs that meet both parts, and the ranges over "
            "the adaptive runs there): " + "; ".join(per_scene) + ".")
    opening = (f"Issue 16's target for the adaptive runs (error within {ERROR_FACTOR}x of the tolerance, cost within {COST_FACTOR}x "
               f"of the cheapest fixed-step run as accurate) is {'met' if everywhere else 'not met'}: {both} of {len(runs)} adaptive "
               f"runs meet it, and in {len(met_cells)} of {len(cells)} (scene, tolerance) cells at least one does"
               + (f"; the error part fails {len(above)} times by being above {ERROR_FACTOR} tol" if above else "") + ".")
    return text, opening


def stiff_comparison(rows, sc, ranks):
    """[(bound, cheapest implicit-family run, cheapest explicit, cheapest rk4)] at each error bound
    up to STIFF_BOUND, among the stable runs of a scene on `ranks` ranks (adaptive ones included)."""
    mine = [r for r in rows if r["scene"] == sc and ranks_of(r) == ranks and good(r)]
    out = []
    for bound in (t for t in TOLERANCES if t <= STIFF_BOUND):
        ok = [r for r in mine if r["position_error"] <= bound]
        out.append((bound, cheapest([r for r in ok if r["integrator"] not in EXPLICIT]),
                    cheapest(by(ok, integrator="explicit")), cheapest(by(ok, integrator="rk4"))))
    return out


def beats(implicit, other):
    """How many times cheaper the implicit-family run is than the other (inf: the other reaches no such error)."""
    if implicit is None:
        return math.nan
    return math.inf if other is None else cost(other) / cost(implicit)


def stiff_verdict(rows, stiff_scenes, target="stiff_drape"):
    """Issue 16's second target on the stiff drape (and the same comparison on the other stiff
    scenes): (the verdict, a sentence for the opening)."""
    if target not in stiff_scenes:
        return None, None
    parts, opening = [], None
    for sc in [target] + [s for s in stiff_scenes if s != target]:
        for ranks in sorted({ranks_of(r) for r in rows if r["scene"] == sc}):
            cells, met, none = [], [], []
            for bound, imp, ex, rk in stiff_comparison(rows, sc, ranks):
                ratios = [beats(imp, ex), beats(imp, rk)]
                met.append(imp is not None and all(x >= STIFF_FACTOR for x in ratios))
                if imp is None:
                    none.append(bound)
                    continue
                others = [f"{short(x)} {g(cost(x), 2)}, {g(ratio, 2)}x" if x else f"no {m} run this accurate"
                          for m, x, ratio in zip(EXPLICIT, (ex, rk), ratios)]
                cells.append(f"error <= {bound:g}: {short(imp)} {g(cost(imp), 2)} s per simulated s against " + " and ".join(others))
            if none:
                cells.append(f"no implicit or hybrid run reaches {', '.join(f'{b:g}' for b in none)}")
            if not cells:
                continue
            bounds = [bound for bound, *_ in stiff_comparison(rows, sc, ranks)]
            passed = ", ".join(f"{b:g}" for b, ok in zip(bounds, met) if ok)
            missed = ", ".join(f"{b:g}" for b, ok in zip(bounds, met) if not ok)
            verdict = ("met at every bound" if all(met) else "met at no bound" if not any(met) else
                       f"met at error bounds {passed}, not at {missed}")
            head = f"{sc}{' (the target)' if sc == target else ''} on {ranks} rank{'s' if ranks > 1 else ''}: {verdict}"
            why = why_not(rows, sc, ranks) if not all(met) else ""
            parts.append(head + " (at each error bound the cheapest implicit or hybrid run against the cheapest explicit and rk4 "
                         "runs, and how many times its cost each of theirs is): " + "; ".join(cells) + (f". {why}" if why else ""))
            if sc == target and ranks == 1:
                _, imp, ex, rk = stiff_comparison(rows, sc, ranks)[0]
                costs = ", ".join(f"{what} {g(cost(x), 2) if x else 'none'}" for what, x in
                                  (("the cheapest implicit or hybrid run", imp), ("explicit's", ex), ("rk4's", rk)))
                opening = (f"On the stiff drape at errors of {STIFF_BOUND:g} and below, issue 16's target (some implicit or hybrid "
                           f"configuration at least {STIFF_FACTOR}x cheaper than both explicit methods) is, on 1 rank, {verdict} "
                           f"(at error <= {STIFF_BOUND:g}, s per simulated s: {costs}).")
    if not parts:
        return None, None
    return (f"**Issue 16: on the stiff drape at errors of {STIFF_BOUND:g} and below, does some implicit or hybrid configuration beat "
            f"both explicit methods by at least {STIFF_FACTOR}x?** " + " ".join(f"{p}." for p in parts)), opening


def why_not(rows, sc, ranks):
    """Why the implicit family does not win on a stiff scene: the explicit methods at their largest
    stable step against the implicit family at the frame interval and where it first reaches STIFF_BOUND."""
    mine = [r for r in rows if r["scene"] == sc and ranks_of(r) == ranks]
    said = []
    for m in EXPLICIT:
        ok = [r for r in by(mine, integrator=m) if good(r)]
        if ok:
            x = max(ok, key=lambda r: r["dt"])
            said.append(f"{m} at its largest stable step, {step(x['dt'])} s, has error {e(x['position_error'])} for "
                        f"{g(cost(x), 2)} s per simulated s")
    family = [r for r in mine if r["integrator"] not in EXPLICIT and not is_adaptive(r) and good(r)]
    if family:
        frame = max(r["dt"] for r in family)
        at_frame = [r["position_error"] for r in family if r["dt"] == frame]
        reach = [r for r in family if r["position_error"] <= STIFF_BOUND]
        said.append(f"the implicit and hybrid runs at {step(frame)} s have errors {span(at_frame)}"
                    + (f", and a fixed step reaches {STIFF_BOUND:g} only from {step(max(r['dt'] for r in reach))} s down "
                       f"(the cheapest such: {short(cheapest(reach))}, {g(cost(cheapest(reach)), 2)} s per simulated s)" if reach else
                       f", and no fixed-step one reaches {STIFF_BOUND:g}"))
    blown = [r for r in mine if not r["stable"] and r["integrator"] not in EXPLICIT]
    if blown:
        steps = sorted({r["dt"] for r in blown}, reverse=True)
        said.append(f"{', '.join(sorted({r['method'] for r in blown}))} blew up or failed at some step "
                    f"({', '.join(step(d) for d in steps)} s)")
    return ("Why not: " + "; ".join(said)) if said else ""


def verdicts(sweep, more, fig2, orders, slopes, scenes, sizes, plan):
    lines = ["## Verdicts", ""]
    per_frame, ratios = per_frame_verdict(fig2, sizes)
    omega_text = omega_verdict(sweep, [s.name for s in plan.paper.scenes], plan.paper)
    adaptive_text, _ = adaptive_verdict(sweep + more, scenes)
    stiff_text, _ = stiff_verdict(sweep + more, [s.name for s in plan.stiff.scenes])
    for text in (adaptive_text, stiff_text, omega_text, per_frame, growth_verdict(ratios, sizes),
                 accuracy_at_limit_verdict(fig2, sizes), per_step_verdict(fig2, sizes),
                 equal_accuracy_verdict(sweep, scenes), best_method_verdict(sweep, scenes), orders_verdict(slopes, orders),
                 claims_verdict(fig2, sizes, ratios, omega_text)):
        if text:
            lines.append(f"- {text}")
    return "\n".join(lines) + "\n"


def reading(sweep, more, fig2, scenes, stiff_scenes, sizes):
    """The page's opening paragraph: what the tables say, in a few sentences, from the numbers."""
    said = [sentence for sentence in (adaptive_verdict(sweep + more, scenes)[1], stiff_verdict(sweep + more, stiff_scenes)[1]) if sentence]
    loose, tight = TOLERANCES_READ
    for tol in (loose, tight):
        winners = {sc: best_choice(by(sweep, scene=sc)).get(tol) for sc in scenes}
        said.append(f"The cheapest run with an error of at most {tol:g} (of the cloth's size) is "
                    + "; ".join(f"{w['method']} at {step(w['dt'])} s for {sc} ({g(w['seconds_per_simulated_second'], 2)} s per simulated s)"
                                if w else f"none for {sc}" for sc, w in winners.items()) + ".")
    rows = [(n, fig2_times(fig2, n)) for n in sizes]
    fast = [(n, t["rk4"]["ms_per_frame"] / t["hybrid+SOR sweeps"]["ms_per_frame"], t["hybrid+SOR sweeps"]["position_error"])
            for n, t in rows if "rk4" in t and "hybrid+SOR sweeps" in t]
    solved = [(n, t["rk4"]["ms_per_frame"] / t["hybrid+SOR rtol"]["ms_per_frame"]) for n, t in rows if "rk4" in t and "hybrid+SOR rtol" in t]
    if fast:
        said.append("In the paper's comparison (each method at its largest stable step) the hybrid with 4 SOR sweeps per "
                    f"step is {g(min(r for _, r, _ in fast), 2)} to {g(max(r for _, r, _ in fast), 2)} times faster per frame than RK4, "
                    f"but its error there is {e(min(x for *_, x in fast))} to {e(max(x for *_, x in fast))} of the cloth's size; "
                    "with its solve taken to rtol 1e-6 the hybrid is "
                    + (f"{g(min(r for _, r in solved), 2)} to {g(max(r for _, r in solved), 2)} times RK4's speed" if solved else "not timed")
                    + " (above 1: faster).")
    eq = equal_accuracy(sweep, scenes)
    none = [sc for sc, (x, h) in eq.items() if h is None]
    if eq:
        said.append(f"No hybrid run is as accurate as symplectic Euler at its own largest stable step in {len(none)} of {len(eq)} scenes"
                    + (f" ({', '.join(none)})" if none else "") + ".")
    return " ".join(said)


TOLERANCES_READ = (1e-1, 1e-3)
