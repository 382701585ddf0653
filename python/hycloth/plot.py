"""The /stats table of a run against time: energies, the share of free particles that are
implicit, and KSP iterations per step. Agg canvas directly, as in render.py."""
import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .results import ResultsError


def plot_stats(results, output, size=(1000, 900), dpi=100):
    """Writes the three panels into a PNG; returns the number of steps plotted."""
    stats = results.stats
    if not len(stats):
        raise ResultsError(f"{results.path} has no /stats rows: the run wrote no step to plot")
    t = stats["time"]
    kinetic, potential = stats["kinetic_energy"], stats["potential_energy"]
    k0, u0 = results.initial_energies
    if np.isfinite(k0 + u0):  # start the curves at the initial state
        t = np.concatenate([[0.0], t])
        kinetic, potential = np.concatenate([[k0], kinetic]), np.concatenate([[u0], potential])
    free = max(1, results.particles - len(results.mesh.pinned))

    figure = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    energy, implicit, iterations = figure.subplots(3, 1, sharex=True)
    energy.plot(t, kinetic + potential, color="black", label="total")
    energy.plot(t, potential, color="tab:blue", label="potential")
    energy.plot(t, kinetic, color="tab:red", label="kinetic")
    energy.set_ylabel("energy (J)")
    energy.legend(loc="best", fontsize="small")
    energy.set_title(f"{os.path.basename(results.path)}: {results.integrator}, dt {results.dt:g} s, "
                     f"{results.particles} particles, {results.ranks} rank(s)")

    implicit.plot(stats["time"], 100.0 * stats["implicit_particles"] / free, color="tab:orange")
    implicit.set_ylabel("implicit particles (%)")
    implicit.set_ylim(bottom=0)

    iterations.step(stats["time"], stats["ksp_iterations"], where="post", color="tab:green")
    iterations.set_ylabel("KSP iterations")
    iterations.set_xlabel("time (s)")
    iterations.set_ylim(bottom=0)
    for ax in (energy, implicit, iterations):
        ax.grid(True, alpha=0.3)
    figure.align_ylabels()
    figure.tight_layout()
    figure.savefig(output, dpi=dpi, format="png")
    return len(stats)
