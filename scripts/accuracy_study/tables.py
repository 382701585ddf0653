"""Row selection and Markdown tables for docs/accuracy.md (report.py): which
runs are good, their Pareto front, the cheapest run to an error bound, and the tables."""
import math

from hycloth.accuracy import FRAME

METHOD_ORDER = ["explicit", "rk4", "implicit+CG", "hybrid+SOR sweeps", "hybrid+SOR rtol", "hybrid+CG"]
MARKERS = dict(zip(METHOD_ORDER, "os^vDP"))
TOLERANCES = [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4]


def finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)


def good(r):
    """A run that stayed stable and has an error and a cost."""
    return r["stable"] and finite(r["position_error"]) and finite(r["seconds_per_simulated_second"])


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


def pct(x):
    return f"{100 * x:.0f}%" if finite(x) else "-"


def knobs(r):
    parts = []
    if r["sweeps"] != "":
        parts.append(f"{r['sweeps']} sweep{'' if r['sweeps'] == 1 else 's'}, omega {r['omega']:g}")
    if r["rtol"] != "":
        parts.append(f"rtol {r['rtol']:g}")
    return ", ".join(parts) or "-"


def by(rows, **match):
    return [r for r in rows if all(r[k] == v for k, v in match.items())]


def reference_table(sweep, references, scenes):
    lines = ["| scene | reference | change when its step is halved (position) | (energy) | smallest error in the sweep | ratio |",
             "|---|---|---|---|---|---|"]
    for sc in scenes:
        ref = references[sc]
        errors = [r["position_error"] for r in by(sweep, scene=sc) if good(r) and r["position_error"] > 0]
        smallest = min(errors) if errors else math.nan
        lines.append(f"| {sc} | RK4, dt {ref['dt']:g} s | {e(ref['change'])} | {e(ref['energy_change'])} | {e(smallest)} | "
                     f"{g(smallest / ref['change'] if ref['change'] > 0 else math.inf)} |")
    return "\n".join(lines)


def run_table(rows):
    lines = ["| method | dt (s) | solver | error | energy error | s per sim. s | ms/frame | ms/step | implicit | KSP its |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['dt']:g} | {knobs(r)} | {e(r['position_error'])} | {e(r['energy_error'])} | "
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
        lines.append(f"| {m} | {len(mine)} ({len(ok)}) | {g(limit)}" + (f" (some run blew up at {', '.join(f'{d:g}' for d in unstable)})" if unstable else "")
                     + (f" | {g(cheap['seconds_per_simulated_second'])}, {e(cheap['position_error'])} ({cheap['dt']:g} s, {knobs(cheap)})"
                        f" | {e(accurate['position_error'])}, {g(accurate['seconds_per_simulated_second'])} ({accurate['dt']:g} s, {knobs(accurate)}) |"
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
            cells.append(f"{r['method']} ({r['dt']:g} s{', ' + knobs(r) if knobs(r) != '-' else ''}): {g(r['seconds_per_simulated_second'], 2)}"
                         if r else "none")
        lines.append(f"| {sc} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def omega_table(sweep, sc, plan):
    lines = ["| sweeps | " + " | ".join(f"omega {w:g}" for w in plan.omegas) + " | ms/step (omega 1) |",
             "|---" * (len(plan.omegas) + 2) + "|"]
    for k in plan.sweeps:
        cells, cost = [], math.nan
        for w in plan.omegas:
            r = [r for r in by(sweep, scene=sc, method="hybrid+SOR sweeps", sweeps=k, omega=w) if r["dt"] == plan.sor_dt]
            cells.append(e(r[0]["position_error"]) if r and good(r[0]) else "unstable" if r else "-")
            if r and w == plan.omegas[0]:
                cost = r[0]["ms_per_step"]
        lines.append(f"| {k} | " + " | ".join(cells) + f" | {g(cost)} |")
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
