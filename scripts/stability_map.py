"""Where explicit integration is stable, measured, against the paper's criterion kappa <= 0.2, and
the machinery the stability suite (tests/test_stability.py) measures its hard cases with.

The map: a free 8x8 cloth (no gravity, no pins) released from 10% stretch, over a grid of
(k_s, h), run with `explicit` and with `hybrid`. Its springs have one law in tension and in
compression (-hc_kc = -hc_ks: the criterion's k is then k_s whatever the state), shear and bending
at the default ratios to k_s (0.4 and 0.02, so k_s is the stiffest family), and no damping
(k_d = 0: kappa = h^2 k_s / m, and the energy of a stable run stays bounded without decaying).
The lightest particle is a corner, a quarter of an interior particle's mass; the map's kappa is
the criterion's largest, at that corner: kappa = (h / m_corner)(k_s h + 2 k_d).

Stable, precisely: the run of MAP_STEPS steps ends normally (exit 0: no blow-up detected, no
failed solve), every energy in /stats is finite, the total energy never exceeds twice its initial
value, and no structural spring is ever longer than 1.5 times its rest length (the initial
1.1 released: an unstable run passes all three bounds within a few steps of losing stability).

Theory: symplectic Euler on an undamped mass-spring chain is stable for omega h < 2, omega^2 =
4 k / m its highest mode (h^2 k / m < 1: kappa < 1 with the particle's own mass). The grid's
exact linear limit is computed too: the spectral radius of the step's amplification matrix,
linearised at the initial (10% stretched) state, is at most 1 up to h_lin.

Run as scripts/stability_map: writes docs/stability.md and docs/stability_map.png (the suite's
results table is made by running each hard case of tests/test_stability.py once at 1 rank).
"""
import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

REPO = Path(__file__).resolve().parent.parent
HYCLOTH = REPO / "build" / "hycloth"
PYTHON = REPO / "build" / "venv" / "bin" / "python"
DOCS = REPO / "docs"

# the map's scene; every point adds -hc_ks, -hc_kc, -hc_kshear, -hc_kbend, -hc_dt, -hc_integrator
MAP_NX = 8
MAP_STEPS = 400
MAP_STRETCH = 1.1
MAP_SCENE = ["-hc_nx", MAP_NX, "-hc_ny", MAP_NX, "-hc_effects", "none", "-hc_pins", "none", "-hc_kd", 0,
             "-hc_initial_stretch", MAP_STRETCH, "-hc_steps", MAP_STEPS, "-hc_output_every", 20]
MAP_ENERGY_FACTOR = 2.0
MAP_STRAIN_BOUND = 1.5
THRESHOLD = 0.2
# the hybrid's linear solver in the hard cases and the map: CG (the hybrid's SOR then sweeps
# symmetrically). The default Richardson + SOR (omega 1, at most 2000 sweeps) does not reach
# rtol 1e-6 at these steps once h^2 k/m is in the thousands: tests/test_stability.py shows it
# fails loudly there, and stays stable with -hc_ksp_fail warn
HYBRID_CG = ["-ksp_type", "cg"]

# the defaults of docs/options.md that the measurements need
DEFAULTS = {"hc_ks": 25.0, "hc_kc": 250.0, "hc_kshear": 10.0, "hc_kbend": 0.5, "hc_kd": 0.005,
            "hc_gravity": "0,0,-9.81", "hc_effects": "gravity"}


def command(args, ranks=1):
    return ["mpiexec", "-n", str(ranks), str(HYCLOTH)] + [str(a) for a in args]


@dataclass
class Run:
    """One run of the executable: its exit status, what it printed and its output file."""
    returncode: int
    text: str
    path: Path


def run_hycloth(args, workdir, name="run", ranks=1):
    out = Path(workdir) / f"{name}.h5"
    proc = subprocess.run(command(list(args) + ["-hc_output", out], ranks), cwd=workdir, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=600)
    return Run(proc.returncode, proc.stdout + proc.stderr, out)


def option_value(options, name):
    """An option of the run (parsed from the file's `options` attribute), or its default."""
    from hycloth.results import parse_options
    value = parse_options(options).get(name)
    return DEFAULTS.get(name) if value is None else value


def materials(options):
    """{family: (k, k_c)} of the run (no regions), family 0 structural, 1 shear, 2 bending."""
    ks, kc = float(option_value(options, "hc_ks")), float(option_value(options, "hc_kc"))
    kshear, kbend = float(option_value(options, "hc_kshear")), float(option_value(options, "hc_kbend"))
    return {0: (ks, kc), 1: (kshear, kshear), 2: (kbend, kbend)}


def gravity(options):
    effects = str(option_value(options, "hc_effects")).split(",")
    if "gravity" not in effects:
        return np.zeros(3)
    return np.array([float(c) for c in str(option_value(options, "hc_gravity")).split(",")])


def elastic_energy(x, springs, family, rest, material):
    """The springs' energy as src/springs.c counts it: 1/2 k (l - L)^2, k_c for a compressed
    structural spring."""
    length = np.linalg.norm(x[springs[:, 0]] - x[springs[:, 1]], axis=1)
    k = np.array([material[f][0] for f in family])
    kc = np.array([material[f][1] for f in family])
    stiffness = np.where((length < rest) & (family == 0), kc, k)
    return 0.5 * np.sum(stiffness * (length - rest) ** 2)


@dataclass
class Measurement:
    """What a run's output says about its stability. Energies are in J; `energy_gain` is
    max_t E(t) - E(0) over every step in /stats (E = kinetic + potential, gravity included),
    `energy_scale` the cloth's: its initial kinetic and elastic energy plus m_total |g| L (L its
    initial bounding-box diagonal; 9.81 when there is no gravity, as the blow-up detection uses).
    `strain` is the largest structural length / rest length over the output frames."""
    returncode: int
    text: str
    complete: bool
    steps_requested: int
    steps_done: int
    finite: bool
    e0: float
    energy: np.ndarray  # E(t) at steps 1..steps_done
    energy_gain: float
    energy_scale: float
    strain: float
    ksp_failures: int
    ksp_max_iterations: int
    frames: list = field(repr=False, default_factory=list)  # output steps
    data: dict = field(repr=False, default_factory=dict)

    @property
    def relative_gain(self):
        return self.energy_gain / self.energy_scale

    @property
    def energy_ratio(self):
        """max E(t) / E(0) when E(0) > 0, else nan (a hanging cloth's E(0) is negative)."""
        return float(np.max(np.concatenate([[self.e0], self.energy])) / self.e0) if self.e0 > 0 else float("nan")


def measure(run, initial_from_frame=False):
    """Reads a run's output (complete or not). initial_from_frame: the initial energy from the
    first output frame rather than the file's attributes, for a state set from Python after
    set-up (the attributes hold the energies of the state at set-up)."""
    with h5py.File(run.path, "r") as f:
        options = f.attrs["options"]
        options = options.decode() if isinstance(options, bytes) else str(options)
        stats = f["stats"][()]
        mesh = {k: f["mesh"][k][()] for k in ("rest_position", "mass", "springs", "spring_family", "pinned")}
        mesh["faces"] = f["mesh"]["quads"][()] if "quads" in f["mesh"] else f["mesh"]["triangles"][()]
        springs = mesh["springs"].reshape(-1, 2)
        rest = np.linalg.norm(mesh["rest_position"][springs[:, 0]] - mesh["rest_position"][springs[:, 1]], axis=1)
        frames = [(int(k), float(f["steps"][k].attrs["time"]), f["steps"][k]["position"][()], f["steps"][k]["velocity"][()])
                  for k in sorted(f["steps"])]
        complete, requested = bool(f.attrs["complete"]), int(f.attrs["steps"])
        k0, u0 = float(f.attrs["initial_kinetic_energy"]), float(f.attrs["initial_potential_energy"])
    mass, g = mesh["mass"], gravity(options)
    x0, v0 = frames[0][2], frames[0][3]
    gravity0 = -np.sum(mass * (x0 @ g))
    if initial_from_frame:
        elastic0 = elastic_energy(x0, springs, mesh["spring_family"], rest, materials(options))
        k0 = 0.5 * np.sum(mass * np.sum(v0 ** 2, axis=1))
        e0 = k0 + elastic0 + gravity0
    else:
        e0 = k0 + u0
        elastic0 = u0 - gravity0
    diagonal = np.linalg.norm(x0.max(axis=0) - x0.min(axis=0))
    scale = k0 + elastic0 + mass.sum() * (np.linalg.norm(g) if g.any() else 9.81) * diagonal
    energy = stats["kinetic_energy"] + stats["potential_energy"]
    structural = springs[mesh["spring_family"] == 0]
    structural_rest = rest[mesh["spring_family"] == 0]
    positive = structural_rest > 0
    strain, finite = 0.0, bool(np.all(np.isfinite(energy)))
    for _, _, x, v in frames:
        finite = finite and bool(np.all(np.isfinite(x)) and np.all(np.isfinite(v)))
        if np.all(np.isfinite(x)) and positive.any():
            length = np.linalg.norm(x[structural[positive, 0]] - x[structural[positive, 1]], axis=1)
            strain = max(strain, float(np.max(length / structural_rest[positive])))
    gain = float(np.max(energy) - e0) if len(energy) else 0.0
    return Measurement(run.returncode, run.text, complete, requested, len(stats), finite, float(e0), energy, gain,
                       float(scale), strain, int(np.sum(stats["ksp_reason"] < 0)) if len(stats) else 0,
                       int(stats["ksp_iterations"].max()) if len(stats) else 0, frames,
                       {"options": options, "mesh": mesh, "springs": springs, "rest": rest, "stats": stats, "gravity": g})


# -- the map

def map_material(ks):
    return ["-hc_ks", ks, "-hc_kc", ks, "-hc_kshear", 0.4 * ks, "-hc_kbend", 0.02 * ks]


def grid_masses(nx, density=0.2, width=1.0):
    """Interior, edge and corner masses of the default nx x nx grid of the map."""
    interior = density * (width / (nx - 1)) ** 2
    return interior, interior / 2, interior / 4


def map_kappa(ks, dt, kd=0.0, nx=MAP_NX):
    """The criterion's largest kappa on the map's cloth: at a corner, the lightest particle."""
    return dt / grid_masses(nx)[2] * (ks * dt + 2 * kd)


def dt_at_kappa(ks, kappa, kd=0.0, nx=MAP_NX):
    """The step at which the map's largest kappa equals `kappa`."""
    m = grid_masses(nx)[2]
    return (-2 * kd + math.sqrt(4 * kd * kd + 4 * ks * kappa * m)) / (2 * ks)


def chain_limit_dt(ks, nx=MAP_NX):
    """omega h = 2 for a chain of interior particles, omega^2 = 4 k / m."""
    return 2 / math.sqrt(4 * ks / grid_masses(nx)[0])


def linear_limit_dt(ks, nx=MAP_NX, stretch=MAP_STRETCH):
    """The largest h at which symplectic Euler, linearised at the map's initial state (undamped),
    has spectral radius <= 1: h^2 lambda_max(M^-1 K) <= 4, K the tangent stiffness there."""
    dx = 1.0 / (nx - 1)
    rest = np.array([[i * dx, 0.0, -j * dx] for j in range(nx) for i in range(nx)])
    x = rest.mean(axis=0) + stretch * (rest - rest.mean(axis=0))
    pairs = []
    for j in range(nx):
        for i in range(nx):
            p = j * nx + i
            if i + 1 < nx: pairs.append((p, p + 1, ks))
            if j + 1 < nx: pairs.append((p, p + nx, ks))
            if i + 1 < nx and j + 1 < nx:
                pairs += [(p, p + nx + 1, 0.4 * ks), (p + 1, p + nx, 0.4 * ks)]
            if i + 2 < nx: pairs.append((p, p + 2, 0.02 * ks))
            if j + 2 < nx: pairs.append((p, p + 2 * nx, 0.02 * ks))
    K = np.zeros((3 * nx * nx, 3 * nx * nx))
    for a, b, k in pairs:
        d = x[a] - x[b]
        l, L = np.linalg.norm(d), np.linalg.norm(rest[a] - rest[b])
        u = d / l
        block = k * (np.outer(u, u) + (1 - L / l) * (np.eye(3) - np.outer(u, u)))
        for p, q, s in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
            K[3 * p:3 * p + 3, 3 * q:3 * q + 3] += s * block
    interior, edge, corner = grid_masses(nx)
    m = np.array([(edge if (i in (0, nx - 1)) != (j in (0, nx - 1)) else corner if i in (0, nx - 1) else interior)
                  for j in range(nx) for i in range(nx)])
    minv = np.repeat(1 / np.sqrt(m), 3)
    lam = np.linalg.eigvalsh(minv[:, None] * K * minv[None, :]).max()
    return 2 / math.sqrt(lam)


@dataclass
class MapPoint:
    integrator: str
    ks: float
    dt: float
    kappa: float
    stable: bool
    why: str
    steps_done: int
    strain: float
    energy_ratio: float


def map_point(integrator, ks, dt, workdir, solver=()):
    """Runs one point of the map and says whether it is stable (the definition above)."""
    args = MAP_SCENE + map_material(ks) + ["-hc_dt", dt, "-hc_integrator", integrator] + list(solver)
    m = measure(run_hycloth(args, workdir, f"map_{integrator}_{ks:g}_{dt:g}"))
    why = []
    if m.returncode != 0:
        why.append("KSP failure" if "linear solve failed" in m.text else "blow-up detected" if "Step " in m.text else f"exit {m.returncode}")
    if not m.finite:
        why.append("not finite")
    if m.energy.size and np.max(m.energy) > MAP_ENERGY_FACTOR * m.e0:
        why.append("energy above 2 E0")
    if m.strain > MAP_STRAIN_BOUND:
        why.append("strain above 1.5")
    return MapPoint(integrator, ks, dt, map_kappa(ks, dt), not why, ", ".join(why) or "stable", m.steps_done, m.strain, m.energy_ratio)


MAP_KS = [25 * 4 ** i for i in range(7)]            # 25 to 102,400 N/m
MAP_DT = list(np.geomspace(2e-5, 2e-2, 19))         # 0.02 ms to 20 ms, 6 per decade (a factor 1.47)


def explicit_boundary(points, ks):
    """The largest stable step below the smallest unstable one, at this k_s, and that unstable step."""
    row = sorted((p for p in points if p.ks == ks), key=lambda p: p.dt)
    first_bad = next((p.dt for p in row if not p.stable), None)
    last_good = max((p.dt for p in row if p.stable and (first_bad is None or p.dt < first_bad)), default=None)
    return last_good, first_bad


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
             "`-newton`: with `-hc_newton_its 20`, finding 5; `-project`: with `-hc_contact project`, finding 2; `hybrid-sor`: "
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
             "energy below 10 S after every step), stays finite, never enters a collider and its strain stays "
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
    sys.path.insert(0, str(REPO / "python"))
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
