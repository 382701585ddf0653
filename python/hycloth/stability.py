"""hycloth.stability: the stability study's measurements, shared by scripts/stability_map (which
makes docs/stability.md) and the tests (tests/test_stability.py, tests/test_newton.py).

A run's stability is read from its output (measure): the total energy E = kinetic + elastic +
gravity potential at every step against its initial value and the cloth's energy scale, the
structural strain over the output frames, failed solves. The options a measurement needs come
from the run's own `options` attribute, and those it did not set from the executable
(program_default): never from a copy of the defaults.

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
linearised at the initial (10% stretched) state, is at most 1 up to h_lin."""
import functools
import math
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from . import runs
from .results import parse_options

# the map's scene; every point adds -hc_ks, -hc_kc, -hc_kshear, -hc_kbend, -hc_dt, -hc_integrator
MAP_NX = 8
MAP_STEPS = 400
MAP_STRETCH = 1.1
MAP_SCENE = ["-hc_nx", MAP_NX, "-hc_ny", MAP_NX, "-hc_effects", "none", "-hc_pins", "none", "-hc_kd", 0,
             "-hc_initial_stretch", MAP_STRETCH, "-hc_steps", MAP_STEPS, "-hc_output_every", 20]
MAP_ENERGY_FACTOR = 2.0
MAP_STRAIN_BOUND = 1.5
THRESHOLD = 0.2  # the paper's bound on kappa
# the hybrid's linear solver in the hard cases and the map: CG (the hybrid's SOR then sweeps
# symmetrically). The default Richardson + SOR (omega 1, at most 2000 sweeps) does not reach
# rtol 1e-6 at these steps once h^2 k/m is in the thousands: tests/test_stability.py shows it
# fails loudly there, and stays stable with -hc_ksp_fail warn
HYBRID_CG = ["-ksp_type", "cg"]
RUN_TIMEOUT = 600  # seconds

# every effect named, so that -help prints their options too
EVERY_EFFECT = ["-hc_effects", "gravity,drag,wind,plane,sphere,box"]
# a free 2x2 cloth at rest, its springs at their rest lengths and undamped: in one explicit step
# only the effects move it, v1 = h a
PROBE = ["-hc_nx", 2, "-hc_ny", 2, "-hc_pins", "none", "-hc_kd", 0, "-hc_integrator", "explicit", "-hc_steps", 1,
         "-hc_output_every", 1]


def run(args, workdir, name="run", ranks=1):
    """Runs the executable with `args` on `ranks` ranks in `workdir`, writing `name`.h5 there;
    returns the runs.Result (a failed run too)."""
    workdir = Path(workdir)
    return runs.run(args, ranks, cwd=workdir, output=workdir / f"{name}.h5", timeout=RUN_TIMEOUT)


@functools.lru_cache(maxsize=None)
def _probe(exe, args):
    """(the effects -hc_view names, the acceleration of the probe's first step) of PROBE + args."""
    with tempfile.TemporaryDirectory(prefix="hycloth-probe-") as work:
        result = runs.run(PROBE + list(args) + ["-hc_view"], ranks=None, cwd=work, exe=exe,
                          output=Path(work) / "probe.h5", check=True)
        effects = re.search(r"^\s*effects:(.*)$", result.stdout, re.M)[1].split()
        with result:
            acceleration = result.results.velocities(1).mean(axis=0) / result.results.dt
    # the step's rounding (h a / h) is far below 12 significant digits
    return tuple(e for e in effects if e != "none"), tuple(float(f"{a:.12g}") for a in acceleration)


def default_effects(exe=None):
    """The effects a run that does not name -hc_effects builds, as its -hc_view names them."""
    return list(_probe(str(runs.executable(exe)), ())[0])


def default_gravity(exe=None):
    """The gravity effect's acceleration when -hc_gravity is not given, measured: one explicit
    step of PROBE with -hc_effects gravity, v1 / h."""
    return np.array(_probe(str(runs.executable(exe)), ("-hc_effects", "gravity"))[1])


def program_default(name, exe=None):
    """The executable's default of option `name` (no dash), as text: what its -help prints
    (runs.option_defaults, every effect named). -help cannot show two that the measurements need
    (PETSc 3.18 prints only the first value of an array option that is not set, and no default
    of a string array), so these are asked of the program by a run: hc_effects (default_effects)
    and hc_gravity (default_gravity)."""
    if name == "hc_effects":
        return ",".join(default_effects(exe)) or "none"
    if name == "hc_gravity":
        return ",".join(f"{c:.12g}" for c in default_gravity(exe))
    default = runs.option_defaults(EVERY_EFFECT, exe)[name]
    if default is None:
        raise ValueError(f"-{name}: the executable's -help does not show its default (an array option)")
    return default


def option_value(options, name):
    """An option of the run (parsed from the file's `options` attribute), or its default."""
    value = parse_options(options).get(name)
    return program_default(name) if value is None else value


def materials(options):
    """{family: (k, k_c)} of the run (no regions), family 0 structural, 1 shear, 2 bending."""
    ks, kc = float(option_value(options, "hc_ks")), float(option_value(options, "hc_kc"))
    kshear, kbend = float(option_value(options, "hc_kshear")), float(option_value(options, "hc_kbend"))
    return {0: (ks, kc), 1: (kshear, kshear), 2: (kbend, kbend)}


def gravity(options):
    """The run's gravitational acceleration (zero when it does not name the gravity effect)."""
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
    """Reads a run's output (the output file of a runs.Result, complete or not).
    initial_from_frame: the initial energy from the first output frame rather than the file's
    attributes, for a state set from Python after set-up (the attributes hold the energies of
    the state at set-up)."""
    with h5py.File(run.output, "r") as f:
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


def grid_masses(nx, density=None, width=None):
    """Interior, edge and corner masses of the default nx x nx grid of the map (the default
    -hc_density and -hc_width, read from the executable, unless given)."""
    density = float(program_default("hc_density")) if density is None else density
    width = float(program_default("hc_width")) if width is None else width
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
    m = measure(run(args, workdir, f"map_{integrator}_{ks:g}_{dt:g}"))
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
