"""Row selection and Markdown tables for docs/accuracy.md (report.py): which
runs are good, their Pareto front, the cheapest run to an error bound, the adaptive runs against
the fixed steps, 1 rank against 2, and the tables."""
import math

from hycloth.accuracy import ADAPTIVE, FRAME, adaptive_method

FIXED_METHODS = ["explicit", "rk4", "implicit+CG", "hybrid+SOR sweeps", "hybrid+SOR rtol", "hybrid+CG",
                 "implicit", "hybrid", "bdf2", "hybrid_bdf2"]
ADAPTIVE_METHODS = [adaptive_method(m) for m in ADAPTIVE]
METHOD_ORDER = FIXED_METHODS + ADAPTIVE_METHODS
MARKERS = dict(zip(METHOD_ORDER, "os^vDP<>phX*dH"))
TOLERANCES = [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4]
# issue 16's target for the adaptive runs: an error within this factor of the tolerance (either
# way), at a cost within this factor of the cheapest fixed-step run that is as accurate
ERROR_FACTOR = 3
COST_FACTOR = 2


def finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)


def good(r):
    """A run that stayed stable and has an error and a cost."""
    return r["stable"] and finite(r["position_error"]) and finite(r["seconds_per_simulated_second"])


def is_adaptive(r):
    """A run with -hc_adapt_tol (a CSV from before the adaptive runs has no tol column)."""
    return r.get("tol", "") != ""


def ranks_of(r):
    return r.get("ranks") or 1


def cost(r):
    return r["seconds_per_simulated_second"]


def cheapest(rows):
    return min(rows, key=cost, default=None)


def pareto(rows):
    """The runs no other run beats on both cost and error, cheapest first."""
    front, best = [], math.inf
    for r in sorted((r for r in rows if good(r)), key=lambda r: (r["seconds_per_simulated_second"], r["position_error"])):
        if r["position_error"] < best:
            front.append(r)
            best = r["position_error"]
    return front


def e(x, digits=2):
    return f"{x:.{digits}e}" if finite(x) else "-"


def g(x, digits=3):
    return f"{x:.{digits}g}" if finite(x) else "-"


def step(dt):
    """A step as written: 0.005, or 1/480 where the decimal would be rounded (the stiff scenes' parts of 1/30 s)."""
    if not finite(dt) or dt <= 0:
        return "-"
    if float(f"{dt:g}") == dt:
        return f"{dt:g}"
    n = round(1 / dt)
    return f"1/{n}" if abs(n * dt - 1) < 1e-9 else f"{dt:g}"


def pct(x):
    return f"{100 * x:.0f}%" if finite(x) else "-"


def knobs(r):
    parts = []
    if r["sweeps"] != "":
        parts.append(f"{r['sweeps']} sweep{'' if r['sweeps'] == 1 else 's'}, omega {r['omega']:g}")
    if r["rtol"] != "":
        parts.append(f"rtol {r['rtol']:g}")
    if is_adaptive(r):
        parts.append(f"tol {r['tol']:g}")
    return ", ".join(parts) or "-"


def cell(text):
    """Text fit for a Markdown table cell."""
    return str(text).replace("|", "/")


def by(rows, **match):
    return [r for r in rows if all(r.get(k) == v for k, v in match.items())]


def short(r):
    """A run in a few words: its method, step and knobs."""
    return f"{r['method']} ({step(r['dt'])} s{', ' + knobs(r) if knobs(r) != '-' else ''})"


def reference_table(sweep, references, scenes):
    lines = ["| scene | reference | change when its step is halved (position) | (energy) | smallest error in the sweep | ratio |",
             "|---|---|---|---|---|---|"]
    for sc in scenes:
        ref = references[sc]
        errors = [r["position_error"] for r in by(sweep, scene=sc) if good(r) and r["position_error"] > 0]
        smallest = min(errors) if errors else math.nan
        lines.append(f"| {sc} | RK4, dt {step(ref['dt'])} s | {e(ref['change'])} | {e(ref['energy_change'])} | {e(smallest)} | "
                     f"{g(smallest / ref['change'] if ref['change'] > 0 else math.inf)} |")
    return "\n".join(lines)


def run_table(rows):
    lines = ["| method | dt (s) | solver | error | energy error | s per sim. s | ms/frame | ms/step | implicit | KSP its |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {step(r['dt'])} | {knobs(r)} | {e(r['position_error'])} | {e(r['energy_error'])} | "
                     f"{g(r['seconds_per_simulated_second'])} | {g(r['ms_per_frame'])} | {g(r['ms_per_step'])} | "
                     f"{pct(r['implicit_fraction'])} | {g(r['ksp_iterations'])} |")
    return "\n".join(lines)


def method_summary(rows):
    """Per method: the stability limit found, its cheapest and its most accurate stable run."""
    lines = ["| method | runs (stable) | largest stable dt | cheapest: s per sim. s, error | most accurate: error, s per sim. s |",
             "|---|---|---|---|---|"]
    for m in METHOD_ORDER:
        mine = by(rows, method=m)
        ok = [r for r in mine if good(r)]
        if not mine:
            continue
        cheap = min(ok, key=lambda r: r["seconds_per_simulated_second"]) if ok else None
        accurate = min(ok, key=lambda r: r["position_error"]) if ok else None
        unstable = sorted({r["dt"] for r in mine if not r["stable"]})
        limit = max((r["dt"] for r in ok), default=math.nan)
        lines.append(f"| {m} | {len(mine)} ({len(ok)}) | {step(limit)}" + (f" (some run blew up at {', '.join(step(d) for d in unstable)})" if unstable else "")
                     + (f" | {g(cheap['seconds_per_simulated_second'])}, {e(cheap['position_error'])} ({step(cheap['dt'])} s, {knobs(cheap)})"
                        f" | {e(accurate['position_error'])}, {g(accurate['seconds_per_simulated_second'])} ({step(accurate['dt'])} s, {knobs(accurate)}) |"
                        if ok else " | - | - |"))
    return "\n".join(lines)


def best_choice(rows):
    """For each error bound, the cheapest stable run that meets it."""
    choice = {}
    for tol in TOLERANCES:
        ok = [r for r in rows if good(r) and r["position_error"] <= tol]
        choice[tol] = min(ok, key=lambda r: r["seconds_per_simulated_second"]) if ok else None
    return choice


def best_choice_table(sweep, scenes):
    lines = ["| scene | " + " | ".join(f"error <= {t:g}" for t in TOLERANCES) + " |", "|---" * (len(TOLERANCES) + 1) + "|"]
    for sc in scenes:
        cells = []
        for tol, r in best_choice(by(sweep, scene=sc)).items():
            cells.append(f"{short(r)}: {g(r['seconds_per_simulated_second'], 2)}" if r else "none")
        lines.append(f"| {sc} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def omega_table(sweep, sc, scene_set):
    lines = ["| sweeps | " + " | ".join(f"omega {w:g}" for w in scene_set.omegas) + " | ms/step (omega 1) |",
             "|---" * (len(scene_set.omegas) + 2) + "|"]
    for k in scene_set.sweeps:
        cells, step_cost = [], math.nan
        for w in scene_set.omegas:
            r = [r for r in by(sweep, scene=sc, method="hybrid+SOR sweeps", sweeps=k, omega=w) if r["dt"] == scene_set.sor_dt]
            cells.append(e(r[0]["position_error"]) if r and good(r[0]) else "unstable" if r else "-")
            if r and w == scene_set.omegas[0]:
                step_cost = r[0]["ms_per_step"]
        lines.append(f"| {k} | " + " | ".join(cells) + f" | {g(step_cost)} |")
    return "\n".join(lines)


def fig2_table(fig2, searches, n):
    lines = ["| method | largest stable dt (s) | steps per frame | search: larger candidates | ms per frame | ms per step | implicit | KSP its | unconverged solves | error |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(by(fig2, grid=n), key=lambda r: METHOD_ORDER.index(r["method"])):
        failed = [d for d, ok in searches[(n, r["method"])] if not ok]
        tried = (f"{len(failed)} larger blew up ({failed[0]:g} to {failed[-1]:g})" if len(failed) > 1 else
                 f"{failed[0]:g} blew up" if failed else "the largest candidate")
        name = r["method"] + (f" ({knobs(r)})" if knobs(r) != "-" else "")
        err = e(r["position_error"])
        lines.append(f"| {name} | {r['dt']:g} | {round(FRAME / r['dt'])} | {tried} | {g(r['ms_per_frame'])} | {g(r['ms_per_step'])} | "
                     f"{pct(r['implicit_fraction'])} | {g(r['ksp_iterations'])} | {r['ksp_failures']} of {r['steps']} | {err} |")
    return "\n".join(lines)


def equal_accuracy(sweep, scenes):
    """Per scene: explicit at its largest stable step, against the cheapest hybrid run at least as accurate."""
    out = {}
    for sc in scenes:
        ex = [r for r in by(sweep, scene=sc, method="explicit") if good(r)]
        if not ex:
            continue
        x = max(ex, key=lambda r: r["dt"])
        hy = [r for r in by(sweep, scene=sc) if r["integrator"] == "hybrid" and good(r) and r["position_error"] <= x["position_error"]]
        h = min(hy, key=lambda r: r["seconds_per_simulated_second"]) if hy else None
        out[sc] = (x, h)
    return out


# errors this close are the same: an adaptive run that never took a substep below -hc_dt follows
# the fixed-step run at that step but for round-off
SAME_ERROR = 1e-6


def against_fixed(rows, r):
    """An adaptive run against the cheapest stable fixed-step run of its scene on as many ranks
    whose error is at most the adaptive run's: (that run or None, error / tol, cost / its cost;
    nan where there is none)."""
    fixed = [x for x in rows if x["scene"] == r["scene"] and ranks_of(x) == ranks_of(r) and not is_adaptive(x) and good(x)
             and x["position_error"] <= r["position_error"] * (1 + SAME_ERROR)]
    f = cheapest(fixed) if good(r) else None
    return f, r["position_error"] / r["tol"] if good(r) else math.nan, cost(r) / cost(f) if f else math.nan


def adaptive_target(r, ratio_error, ratio_cost, fixed):
    """(error part met, cost part met) of issue 16's target for one adaptive run; with no fixed-step
    run as accurate, none cheaper reaches its error, and the cost part is met."""
    if not good(r):
        return False, False
    return 1 / ERROR_FACTOR <= ratio_error <= ERROR_FACTOR, fixed is None or ratio_cost <= COST_FACTOR


def adaptive_rows(rows, sc):
    """The adaptive runs of a scene: by tolerance (loosest first), method, ranks."""
    return sorted((r for r in rows if r["scene"] == sc and is_adaptive(r)),
                  key=lambda r: (-r["tol"], METHOD_ORDER.index(r["method"]), ranks_of(r)))


def adaptive_table(rows, sc):
    lines = ["| tol | method | ranks | error | error / tol | largest local estimate / tol | s per sim. s | substeps (rejected) "
             "| smallest substep (s) | cheapest fixed-step run as accurate | its s per sim. s | cost / its | target |",
             "|---" * 13 + "|"]
    for r in adaptive_rows(rows, sc):
        head = f"| {r['tol']:g} | {r['method']} | {ranks_of(r)} |"
        if not good(r):
            lines.append(head + f" failed: {cell(r['message'][:90]) or 'unstable'} |" + " - |" * 8 + " missed |")
            continue
        f, ratio_error, ratio_cost = against_fixed(rows, r)
        error_ok, cost_ok = adaptive_target(r, ratio_error, ratio_cost, f)
        verdict = "met" if error_ok and cost_ok else " and ".join(w for w, ok in (("error", error_ok), ("cost", cost_ok)) if not ok) + " missed"
        lines.append(head + f" {e(r['position_error'])} | {g(ratio_error)} | {g(r.get('error_estimate', math.nan) / r['tol'])} | "
                     f"{g(cost(r))} | {r['substeps']} ({r['rejected_substeps']}) | {g(r['dt_min'])} | "
                     + (f"{short(f)} | {g(cost(f))} | {g(ratio_cost)} |" if f else "none as accurate | - | - |") + f" {verdict} |")
    return "\n".join(lines)


def twin_key(r):
    """What a configuration is, whatever its ranks: its label without the ranks."""
    return r["label"].removesuffix(f" {ranks_of(r)} ranks")


def rank_pairs(sweep, more, sc):
    """[(the 1-rank row, the row on more ranks)] of each configuration a scene ran on both."""
    one = {twin_key(r): r for r in by(sweep, scene=sc)}
    return [(one[twin_key(r)], r) for r in by(more, scene=sc) if twin_key(r) in one]


def ranks_table(sweep, more, sc):
    lines = ["| method | dt (s) | solver | ranks | s per sim. s, 1 rank | on the ranks | speed-up | error, 1 rank | on the ranks |",
             "|---" * 9 + "|"]
    for a, b in rank_pairs(sweep, more, sc):
        ok = good(a) and good(b)
        lines.append(f"| {a['method']} | {step(a['dt'])} | {knobs(a)} | {ranks_of(b)} | {g(cost(a)) if good(a) else 'unstable'} | "
                     f"{g(cost(b)) if good(b) else 'unstable'} | {g(cost(a) / cost(b)) if ok else '-'} | "
                     f"{e(a['position_error'])} | {e(b['position_error'])} |")
    return "\n".join(lines)
