"""Where explicit integration is stable, measured, against the paper's criterion kappa <= 0.2, and
the stability suite's hard cases (tests/test_stability.py) with their results.

The map's scene, what "stable" means there and the theory it is compared with are in
hycloth.stability (python/hycloth/stability.py), the measurements this study shares with the
tests: a free 8x8 cloth released from 10% stretch, undamped, over a grid of (k_s, h), run with
`explicit` and with `hybrid`; the map's kappa is the criterion's largest, at a corner.

Run as scripts/stability_map: writes docs/stability.md and docs/stability_map.png (the suite's
results table is made by running each hard case of tests/test_stability.py once at 1 rank).
"""
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from hycloth.stability import (HYBRID_CG, MAP_DT, MAP_ENERGY_FACTOR, MAP_KS, MAP_NX, MAP_STEPS, MAP_STRAIN_BOUND, MAP_STRETCH,
                               THRESHOLD, chain_limit_dt, dt_at_kappa, explicit_boundary, grid_masses, linear_limit_dt,
                               map_kappa, map_point)

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"


def draw(points, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
    ks_line = np.geomspace(MAP_KS[0] / 1.5, MAP_KS[-1] * 1.5, 50)
    for ax, integrator, title in zip(axes, ("explicit", "hybrid"), ("explicit (symplectic Euler)", "hybrid (CG)")):
        for p in points:
            if p.integrator != integrator:
                continue
            ax.scatter(p.dt, p.ks, marker="o" if p.stable else "x", color="tab:green" if p.stable else "tab:red", s=28)
        ax.plot([dt_at_kappa(k, THRESHOLD) for k in ks_line], ks_line, "k-", label="kappa = 0.2 (the paper's threshold)")
        ax.plot([linear_limit_dt(k) for k in ks_line[::7]], ks_line[::7], "b--", label="linear limit of the grid (rho = 1)")
        ax.plot([chain_limit_dt(k) for k in ks_line], ks_line, "m:", label="chain of interior particles: omega h = 2")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(MAP_DT[0] / 1.3, MAP_DT[-1] * 1.3)
        ax.set_xlabel("time step h (s)")
        ax.set_title(title)
    axes[0].set_ylabel("k_s = k_c (N/m)")
    axes[0].scatter([], [], marker="o", color="tab:green", label="stable")
    axes[0].scatter([], [], marker="x", color="tab:red", label="unstable")
    axes[0].legend(fontsize=7, loc="lower left", framealpha=0.9)
    fig.suptitle(f"Stability of a free {MAP_NX}x{MAP_NX} cloth released from 10% stretch, {MAP_STEPS} steps, k_d = 0", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def map_section(points):
    lines = ["## The stability map", "",
             f"A free {MAP_NX}x{MAP_NX} cloth, 1 m square (0.2 kg), no gravity, no pins, released from "
             f"{MAP_STRETCH:g} times its rest size; -hc_kc = -hc_ks (one spring law, so the criterion's k is "
             "k_s in tension and in compression), -hc_kshear 0.4 k_s, -hc_kbend 0.02 k_s (the default ratios: "
             "structural is the stiffest family), -hc_kd 0. The criterion's largest kappa is at a corner "
             f"(m = {grid_masses(MAP_NX)[2]:.3g} kg, a quarter of an interior particle's "
             f"{grid_masses(MAP_NX)[0]:.3g} kg): kappa = h^2 k_s / m_corner. "
             f"Each point is {MAP_STEPS} steps. **Stable** means: the run ends normally (no blow-up detected, no "
             f"failed solve), every energy is finite, the total energy never exceeds {MAP_ENERGY_FACTOR:g} E(0), "
             f"and no structural spring ever exceeds {MAP_STRAIN_BOUND:g} times its rest length.", "",
             "![stability map](stability_map.png)", "",
             "Theory, for comparison: symplectic Euler on an undamped chain of masses m and springs k is "
             "stable for omega h < 2 with omega^2 = 4 k / m (h^2 k / m < 1). The grid's own limit, computed "
             "here, is where the spectral radius of the step linearised at the initial state reaches 1: "
             "h_lin = 2 / sqrt(lambda_max(M^-1 K)), K with shear and bending; its highest mode is on the "
             "light edges. Both scale as 1 / sqrt(k_s), as the kappa = 0.2 line does, so their ratios to it do "
             "not depend on k_s.", "",
             "| k_s (N/m) | h at kappa = 0.2 | largest stable h | smallest unstable h | kappa there (stable / unstable) "
             "| h_lin (grid) | h chain (interior mass) | largest stable / 0.2 step | hybrid unstable points |",
             "|---|---|---|---|---|---|---|---|---|"]
    ratios = []
    for ks in MAP_KS:
        good, bad = explicit_boundary([p for p in points if p.integrator == "explicit"], ks)
        h02, hlin, hchain = dt_at_kappa(ks, THRESHOLD), linear_limit_dt(ks), chain_limit_dt(ks)
        hybrid_bad = sum(1 for p in points if p.integrator == "hybrid" and p.ks == ks and not p.stable)
        fmt = lambda v: "-" if v is None else f"{v:.3g}"
        kap = f"{fmt(None if good is None else map_kappa(ks, good))} / {fmt(None if bad is None else map_kappa(ks, bad))}"
        ratio = None if good is None else good / h02
        if ratio is not None and bad is not None:
            ratios.append((good / h02, bad / h02, map_kappa(ks, good), map_kappa(ks, bad), hlin / h02))
        lines.append(f"| {ks:g} | {h02:.3g} | {fmt(good)} | {fmt(bad)} | {kap} | {hlin:.3g} | {hchain:.3g} | "
                     f"{fmt(ratio)} | {hybrid_bad} of {sum(1 for p in points if p.integrator == 'hybrid' and p.ks == ks)} |")
    unsafe = [p for p in points if p.integrator == "explicit" and p.kappa <= THRESHOLD and not p.stable]
    lines += ["", f"Every explicit point with kappa <= 0.2 is stable: **{'yes' if not unsafe else 'no'}** "
              f"({sum(1 for p in points if p.integrator == 'explicit' and p.kappa <= THRESHOLD)} points). "
              f"Every hybrid point is stable: **{'yes' if all(p.stable for p in points if p.integrator == 'hybrid') else 'no'}** "
              f"({sum(1 for p in points if p.integrator == 'hybrid')} points, the hybrid's solves by CG, see below)."]
    if ratios:
        lo = min(r[0] for r in ratios)
        hi = max(r[1] for r in ratios)
        k_lo = min(r[2] for r in ratios)
        k_hi = max(r[3] for r in ratios)
        lin = ratios[0][4]
        lines += ["", f"So the measured explicit boundary lies between {lo:.2f} and {hi:.2f} times the step where "
                  f"kappa = 0.2, i.e. at a corner kappa between {k_lo:.2f} (last stable) and {k_hi:.2f} (first unstable) "
                  f"on this grid of steps; the linearised limit of the grid is at {lin:.2f} times the 0.2 step "
                  f"(kappa = {0.2 * lin * lin:.2f} at the corner, h^2 k_s / m = {0.2 * lin * lin / 4:.2f} with the interior mass). "
                  f"The threshold 0.2 is safe here, and conservative by a factor of about {lo:.1f} in the step "
                  f"(about {lo * lo:.0f} in kappa) against the measured boundary, {lin:.1f} ({lin * lin:.1f} in kappa) "
                  "against the linear limit.",
                  "",
                  "Against the chain: omega h < 2 with omega^2 = 4 k / m is h^2 k / m < 1, i.e. kappa < 1 for a "
                  "particle of the chain's own mass m (undamped; with damping k_d the single oscillator's limit is "
                  "exactly kappa < 4 in the criterion's form, h^2 k/m + 2 h k_d/m, and the chain's top mode, with 4 k "
                  "and 4 k_d, gives kappa < 1 again). On the grid the highest mode lives on the edges, whose "
                  "particles are half as heavy as the interior's: there omega h = 2 means h^2 k / m_edge = 1, "
                  "kappa = 2 at the corner (a quarter of the interior mass); the shear springs stiffen the edge a "
                  f"little more, which gives the grid's kappa = {0.2 * lin * lin:.2f}. The chain of interior "
                  "particles (the table's h chain) would allow kappa = 4 at the corner: it is not the grid's "
                  "limit. So the paper's 0.2, applied per particle with its own mass, sits a factor 5 below the "
                  f"chain's kappa < 1 and {lin * lin:.1f} below the grid's own limit: a margin of {lo:.1f} (measured) "
                  f"to {lin:.1f} (linear) in the step."]
    return lines


def run_map(workdir, ks_values=MAP_KS, dt_values=MAP_DT):
    points = []
    for ks in ks_values:
        for dt in dt_values:
            points.append(map_point("explicit", ks, dt, workdir))
            points.append(map_point("hybrid", ks, dt, workdir, HYBRID_CG))
            print(f"k_s {ks:g} h {dt:.3g} kappa {points[-1].kappa:.3g}: explicit {points[-2].why}, hybrid {points[-1].why}", flush=True)
    return points


def suite_section(workdir):
    """Each hard case of tests/test_stability.py at 1 rank, with every integrator it names."""
    sys.path.insert(0, str(REPO / "tests"))
    import test_stability as suite
    lines = ["## The stability suite", "",
             "`tests/test_stability.py` runs each hard case below at 1 and 2 MPI ranks (with the map's tests, about "
             "4 minutes on 2 cores). For `implicit` and `hybrid` (the hybrid's solves by CG, finding 1; "
             "their default step, the paper's iterated where it gains energy, finding 5; `-paper`: the paper's single "
             "linearisation, `-hc_newton_its 1`; `-project`: with `-hc_contact project`, finding 2; `hybrid-sor`: "
             "the hybrid's default solver, SOR with its CG fallback; `-alone`: without the fallback) each case asserts "
             "its criterion: the run completes, everything stays finite, the total energy (kinetic + elastic + gravity) "
             "never exceeds its bound, the structural strain (length / rest length) stays bounded and no particle is inside "
             "a collider. Where `explicit` or `rk4` cannot be stable at the case's step, the case asserts that the "
             "blow-up is detected loudly: non-zero exit, a message naming the step and the particle, and an "
             "output file that opens with `complete` = 0. The numbers below are one run of each at 1 rank, "
             "made by `scripts/stability_map`. Energy gain: max_t (E(t) - its bound(t)) / S, E and the bound as the "
             "case defines them (closed: E(0); in the pins' frame; E(0) plus the wind's largest possible work), S the "
             "cloth's energy scale (initial kinetic + elastic energy + m_total |g| L); negative is below the bound. "
             "Max strain: the largest structural length / rest length over the output frames (a blow-up row: "
             "over the frames written before it stopped). Min clearance: the closest any free particle came to a "
             "collider's surface beyond its thickness (negative is inside; -1e-16 is round-off). A \"bounded\" case "
             "is past what the method guarantees: it completes (so the blow-up detection found its kinetic "
             "energy below 10 S and its total energy at most 1 S above the initial energy and the work done on it "
             "after every step, finding 3), stays finite, never enters a collider and its strain stays "
             "below 10; its energy gain is measured, not asserted (findings 2 and 5). The detailed definitions "
             "are the docstring of `tests/test_stability.py`.", ""]
    for case in suite.CASES:
        lines += [f"- **{case.name}**: {case.what} Criterion: {case.criterion}"]
    lines += ["", "| case | integrator | expected | result | steps | energy gain / S | max strain | min clearance (m) | KSP its (max) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for case in suite.CASES + [suite.default_sor_case()]:
        for integrator in case.integrators:
            outcome = suite.evaluate(case, integrator, 1, Path(workdir))
            gain = "-" if math.isnan(outcome.gain) else f"{outcome.gain:.2e}"
            lines.append(f"| {case.name} | {integrator} | {case.expectation(integrator)} | {outcome.verdict} | "
                         f"{outcome.steps} | {gain} | {outcome.strain:.4g} | "
                         f"{'-' if outcome.clearance is None else f'{outcome.clearance:.3g}'} | {outcome.ksp_its} |")
            print(lines[-1], flush=True)
    lines += suite.FINDINGS
    return lines


def main():
    with tempfile.TemporaryDirectory() as tmp:
        points = run_map(Path(tmp))
        draw(points, DOCS / "stability_map.png")
        text = ["# Stability", "",
                f"Made by `scripts/stability_map`{' ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else ''}: do not edit by hand. "
                "Two parts: where explicit integration is stable, measured against the paper's criterion "
                "kappa = (h/m)(k_s h + 2 k_d) <= 0.2 and against theory, and the hard cases of the stability "
                "suite with their results.", ""]
        text += map_section(points) + [""]
        text += suite_section(Path(tmp))
        (DOCS / "stability.md").write_text("\n".join(text) + "\n")


if __name__ == "__main__":
    main()
