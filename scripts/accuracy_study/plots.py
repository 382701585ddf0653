"""The plots of docs/accuracy.md (PNG, matplotlib's Agg backend): error against time per scene,
error against SOR sweeps per omega, the Fig. 2 times against size, and the convergence orders."""
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from .tables import MARKERS, METHOD_ORDER, by, good, pareto  # noqa: E402


def log_axes(ax, x=True):
    """Log scales with labels on the decades only (minor labels crowd a narrow range)."""
    if x:
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)


def panels(n, width=5.2, height=4.2):
    """A figure of n panels, two to a row, and the n axes (the spare one hidden)."""
    cols = min(2, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    flat = list(axes.flat)
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def save(fig, legend_ax, path, fontsize=7):
    """The legend on one panel, then the figure into path."""
    legend_ax.legend(fontsize=fontsize)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def method_colour(method):
    """One colour per method, the same in every panel (there are more methods than the default cycle's 10 colours)."""
    return plt.get_cmap("tab20")(METHOD_ORDER.index(method) % 20)


def plot_pareto(sweep, scenes, references, path):
    fig, axes = panels(len(scenes))
    for ax, sc in zip(axes, scenes):
        rows = by(sweep, scene=sc)
        for method in METHOD_ORDER:
            mine = [r for r in rows if r["method"] == method and good(r)]
            if not mine:
                continue
            colour = method_colour(method)
            ax.scatter([r["seconds_per_simulated_second"] for r in mine], [r["position_error"] for r in mine],
                       s=12, alpha=0.35, marker=MARKERS[method], color=colour)
            front = pareto(mine)
            # the adaptive runs dashed: their points are tolerances, not steps
            ax.plot([r["seconds_per_simulated_second"] for r in front], [r["position_error"] for r in front],
                    marker=MARKERS[method], label=method, color=colour, ls="--" if method.endswith(" adaptive") else "-")
        ax.axhline(references[sc]["change"], color="k", ls=":", lw=1, label="reference: change on halving its step")
        log_axes(ax)
        ax.set_xlabel("wall seconds per simulated second")
        ax.set_ylabel("RMS position error / cloth size")
        ax.set_title(sc)
    # one legend for every panel, below them: the methods are too many to sit on one panel
    handles = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    order = [m for m in METHOD_ORDER if m in handles] + [k for k in handles if k not in METHOD_ORDER]
    fig.legend([handles[k] for k in order], order, loc="lower center", ncol=4, fontsize=8)
    legend_inches = 0.2 + 0.22 * math.ceil(len(order) / 4)
    fig.tight_layout(rect=(0, legend_inches / fig.get_size_inches()[1], 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_omega(sweep, scenes, scene_set, path):
    fig, axes = panels(len(scenes), height=3.8)
    for ax, sc in zip(axes, scenes):
        for w in scene_set.omegas:
            rows = sorted((r for r in by(sweep, scene=sc, method="hybrid+SOR sweeps", omega=w) if r["dt"] == scene_set.sor_dt),
                          key=lambda r: r["sweeps"])
            ax.plot([r["sweeps"] for r in rows], [r["position_error"] if good(r) else math.nan for r in rows],
                    "o-", label=f"omega {w:g}")
        solved = [r for r in by(sweep, scene=sc, method="hybrid+SOR rtol") if r["dt"] == scene_set.sor_dt and good(r)]
        if solved:
            ax.axhline(solved[0]["position_error"], color="k", ls="--", lw=1, label="solved to rtol 1e-6")
        ax.set_xscale("log", base=2)
        log_axes(ax, x=False)
        ax.set_xlabel(f"SOR sweeps per step (dt {scene_set.sor_dt:g} s)")
        ax.set_ylabel("RMS position error / cloth size")
        ax.set_title(sc)
    save(fig, axes[0], path)


def plot_fig2(fig2, path):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    methods = [m for m in METHOD_ORDER if by(fig2, method=m)]
    for key, ax, label in (("ms_per_frame", axes[0], "ms per frame"), ("ms_per_step", axes[1], "ms per step"),
                           ("position_error", axes[2], "error (against RK4 at half its step)")):
        for m in methods:
            rows = sorted(by(fig2, method=m), key=lambda r: r["grid"])
            ax.plot([r["grid"] ** 2 for r in rows], [r[key] for r in rows], marker=MARKERS[m], label=m)
        log_axes(ax)
        ax.set_xlabel("particles (pendulum, n x n)")
        ax.set_ylabel(label)
        ax.set_title("each method at its largest stable step", fontsize=9)
    save(fig, axes[0], path, fontsize=8)


def plot_orders(orders, slopes, path):
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for m, s in slopes.items():
        rows = sorted(by(orders, method=m), key=lambda r: r["dt"])
        ax.plot([r["dt"] for r in rows], [r["position_error"] for r in rows], marker=MARKERS.get(m, "o"),
                label=f"{m}: slope {s:.2f}")
    log_axes(ax)
    ax.set_xlabel("time step (s)")
    ax.set_ylabel("RMS position error / cloth size")
    save(fig, ax, path, fontsize=8)
