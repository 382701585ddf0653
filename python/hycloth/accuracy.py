"""The accuracy study's runs (scripts/accuracy_study makes docs/accuracy.md from them): run
hycloth on a scene with one configuration, read its HDF5 output, and measure it against a
reference run; and the plans, which runs each version of the study makes.

A run writes a frame every frame interval of its scene (FRAME, or ANIMATION_FRAME for the stiff
scenes; every step size used on a scene divides its interval, so runs at different steps share
their frame times); its cost is the sum of the /stats wall_seconds (the steps only: set-up and
output are left out; with -hc_adapt_tol a step's row counts its rejected substeps too), the
median over repeated runs. The runs go one at a time: 1 rank started without mpiexec, more under
mpiexec (hycloth.runs)."""
import fcntl
import math
import os
import shutil
import statistics
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import runs
from .results import open as open_results

REPO = runs.REPO
FRAME = 0.02  # seconds between output frames of the paper's scenes: 50 frames per second
ANIMATION_FRAME = 1 / 30  # the stiff scenes': an animation's frame, the step their scene files take
GRAVITY = 9.81
# A run whose kinetic energy passes this times the cloth's energy scale stops as blown up. The
# default, 10, let explicit runs at 64x64 whose energy had grown from 0 to 5 times the scale pass as
# stable; the true motion of every scene here stays below half the scale (the CSV's kinetic_peak)
BLOWUP_FACTOR = 1
RUN_TIMEOUT = 900  # seconds; a run that takes longer counts as failed rather than stalling the study

BUILD_LOCK = "/tmp/hycloth-build.lock"  # held by whoever rebuilds build/ (flock ... ninja)

# 1-rank runs start without mpiexec: these keep the singleton from starting a daemon and probing
# network transports, which costs about 0.3 s per process here and does not touch the steps' time
# (a value already in the environment is kept); runs on more ranks keep the same transports, all
# on this machine (runs.environment adds Open MPI's variables for root and oversubscription)
SINGLETON = {"OMPI_MCA_ess_singleton_isolated": "1", "OMPI_MCA_pml": "ob1", "OMPI_MCA_btl": "self,vader"}
TRANSPORTS = {"OMPI_MCA_pml": "ob1", "OMPI_MCA_btl": "self,vader"}
executable = None  # what launch() runs: None for runs.executable() (build/hycloth), or a snapshot of it
environment = {}  # variables of its runs besides SINGLETON: the snapshot's LD_LIBRARY_PATH


def snapshot_build(directory):
    """Copies build/hycloth and its library into `directory` (under the build lock, so never a
    half-written file) and runs those from now on: a rebuild of build/ during a long study then
    neither breaks its runs nor mixes two builds in one table."""
    global executable
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    built = runs.executable()
    with open(BUILD_LOCK, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_SH)
        for name in (built.name, "libhycloth.so"):
            shutil.copy2(built.parent / name, directory / name)
    # the executable's RUNPATH names build/; LD_LIBRARY_PATH comes first
    environment["LD_LIBRARY_PATH"] = f"{directory}:{os.environ['LD_LIBRARY_PATH']}" if os.environ.get("LD_LIBRARY_PATH") else str(directory)
    executable = directory / built.name


@dataclass
class Scene:
    """A scene file plus overrides, simulated for `duration` seconds, a frame written every
    `frame` seconds (every step used on it divides that)."""
    name: str
    yaml: str                      # path from the repository's top directory
    duration: float
    overrides: list = field(default_factory=list)
    frame: float = FRAME

    def frames(self):
        return steps_per(self.duration, self.frame)

    def args(self):
        return ["-options_file_yaml", str(REPO / self.yaml)] + [str(a) for a in self.overrides]


@dataclass
class Config:
    """One way to step a scene: an integrator, a step (with -hc_adapt_tol the largest substep),
    the linear solver's flags and the MPI ranks. `method` names the curve it belongs to; `params`
    are the knobs shown in tables (tol: -hc_adapt_tol's)."""
    method: str
    integrator: str
    dt: float
    solver: list = field(default_factory=list)
    params: dict = field(default_factory=dict)
    ranks: int = 1

    def label(self):
        knobs = " ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in self.params.items())
        return (f"{self.method} dt {self.dt:g}" + (f" {knobs}" if knobs else "")
                + (f" {self.ranks} ranks" if self.ranks > 1 else ""))


@dataclass
class Run:
    """What one configuration did: its frames, energies and cost."""
    ok: bool                       # finished every step without blowing up
    message: str                   # why not, if it did not
    steps: int                     # steps requested
    steps_done: int
    dt: float
    times: np.ndarray              # frame times (s), frame 0 the initial state
    positions: np.ndarray          # (frames, particles, 3)
    energies: np.ndarray           # kinetic + potential at each frame (J)
    walls: list                    # total step wall seconds of each repeat
    implicit_fraction: float       # mean over steps of implicit particles / free particles
    ksp_iterations: float          # mean over steps
    ksp_failures: int              # steps whose solve did not converge (-hc_ksp_fail warn)
    size: float                    # diagonal of the rest shape's bounding box (m)
    energy_scale: float            # total mass x g x size (J)
    kinetic_peak: float = math.nan  # largest kinetic energy of the steps over energy_scale
    frame: float = FRAME           # the scene's frame interval (s)
    substeps: int = 0              # accepted substeps over all steps (one per step without -hc_adapt_tol)
    rejected_substeps: int = 0     # substeps -hc_adapt_tol's controller rejected and took again
    dt_min: float = math.nan       # the smallest and the largest accepted substep (s)
    dt_max: float = math.nan
    error_estimate: float = math.nan  # the largest estimated local error of an accepted substep, over the size (-hc_adapt_tol)

    @property
    def wall(self):
        """Median over the repeats of the wall time of all the steps (s)."""
        return statistics.median(self.walls) if self.walls else math.nan

    @property
    def simulated(self):
        return self.steps * self.dt

    def per_simulated_second(self):
        return self.wall / self.simulated

    def per_frame(self):
        return self.wall / round(self.simulated / self.frame)

    def per_step(self):
        return self.wall / self.steps


def steps_per(interval, dt):
    """interval / dt as an integer; the study only uses steps that divide the interval."""
    n = round(interval / dt)
    if n < 1 or abs(n * dt - interval) > 1e-9 * interval:
        raise ValueError(f"step {dt:g} s does not divide {interval:g} s")
    return n


def launch(scene, config, output, frames=True):
    """One hycloth process (under mpiexec on more than one rank); returns (exit code, error
    message: PETSc's on one line). Without frames only the first and the last step are written (a
    timing repeat: the output is not timed, but it costs)."""
    steps = steps_per(scene.duration, config.dt)
    args = [*scene.args(), "-hc_integrator", config.integrator, "-hc_dt", repr(config.dt),
            "-hc_steps", str(steps), "-hc_output_every", str(steps_per(scene.frame, config.dt) if frames else steps),
            "-hc_output", str(output), "-hc_ksp_fail", "warn", "-hc_blowup_factor", str(BLOWUP_FACTOR),
            *[str(a) for a in config.solver]]
    single = config.ranks == 1
    env = {**{k: v for k, v in (SINGLETON if single else TRANSPORTS).items() if k not in os.environ}, **environment}
    try:
        result = runs.run(args, ranks=None if single else config.ranks, exe=executable, timeout=RUN_TIMEOUT, env=env)
    except subprocess.TimeoutExpired:
        return -1, f"timed out after {RUN_TIMEOUT} s"
    return result.returncode, "" if result.ok else runs.petsc_error_line(result.stderr + result.stdout)


def column(stats, name, default):
    """A /stats column, or `default` for each row in a file written before it existed."""
    return stats[name] if name in stats.dtype.names else np.full(len(stats), default)


def read(path, ok, message, steps, dt, frame=FRAME):
    with open_results(path, allow_incomplete=True) as r:
        stats = r.stats
        mesh = r.mesh
        free = max(1, r.particles - len(mesh.pinned))
        size = float(np.linalg.norm(mesh.rest_position.max(axis=0) - mesh.rest_position.min(axis=0)))
        steps_in_file = r.steps
        positions = r.all_positions()
        times = r.times
        ke0, pe0 = r.initial_energies
        energy = np.concatenate([[ke0 + pe0], stats["kinetic_energy"] + stats["potential_energy"]])
        energies = energy[np.minimum(steps_in_file, len(energy) - 1)]
        substeps = column(stats, "substeps", 1)
        return Run(ok=ok and r.complete, message=message, steps=steps, steps_done=len(stats), dt=dt,
                   times=times, positions=positions, energies=energies, walls=[float(stats["wall_seconds"].sum())],
                   implicit_fraction=float(stats["implicit_particles"].mean() / free) if len(stats) else math.nan,
                   ksp_iterations=float(stats["ksp_iterations"].mean()) if len(stats) else math.nan,
                   ksp_failures=int((stats["ksp_reason"] < 0).sum()) if len(stats) else 0,
                   size=size, energy_scale=float(mesh.mass.sum() * GRAVITY * size),
                   kinetic_peak=float(stats["kinetic_energy"].max() / (mesh.mass.sum() * GRAVITY * size)) if len(stats) else math.nan,
                   frame=frame, substeps=int(substeps.sum()), rejected_substeps=int(column(stats, "rejected_substeps", 0).sum()),
                   dt_min=float(column(stats, "dt_min", dt).min()) if len(stats) else math.nan,
                   dt_max=float(column(stats, "dt_max", dt).max()) if len(stats) else math.nan,
                   error_estimate=float(column(stats, "error_estimate", math.nan).max()) if len(stats) else math.nan)


def run(scene, config, work, repeats=1):
    """Runs `config` on `scene` `repeats` times (only once if it fails or takes over LONG_RUN
    seconds) in the directory `work`; the frames come from the first run, the cost is the median
    over all of them."""
    return more_repeats(None, scene, config, work, repeats)


def more_repeats(first, scene, config, work, repeats):
    """`first` (a Run, or None to make one with its frames) timed `repeats` more times."""
    work = Path(work)
    output = work / f"{scene.name}.h5"
    steps = steps_per(scene.duration, config.dt)
    walls = list(first.walls) if first else []
    for repeat in range(repeats):
        code, message = launch(scene, config, output, frames=first is None)
        if not output.exists():
            return Run(False, message or f"exit code {code}, no output", steps, 0, config.dt, np.zeros(0),
                       np.zeros((0, 0, 3)), np.zeros(0), [], math.nan, math.nan, 0, math.nan, math.nan, frame=scene.frame)
        result = read(output, code == 0, message, steps, config.dt, scene.frame)
        walls += result.walls
        first = first or result
        output.unlink()
        if not result.ok or sum(walls) > LONG_RUN:
            break
    first.walls = walls
    return first


def position_error(run, reference):
    """RMS over particles and frames (the initial one left out) of the distance between the
    run's and the reference's positions at the same times, over the cloth's size."""
    if not run.ok:
        return math.nan
    if run.times.shape != reference.times.shape or not np.allclose(run.times, reference.times, rtol=0, atol=1e-9):
        raise ValueError("the run and the reference have different frame times")
    d = run.positions[1:] - reference.positions[1:]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=-1))) / reference.size)


def energy_error(run, reference):
    """RMS over frames of the total energy's difference from the reference's, over the
    cloth's energy scale m_total g size."""
    if not run.ok:
        return math.nan
    d = run.energies[1:] - reference.energies[1:]
    return float(np.sqrt(np.mean(d * d)) / reference.energy_scale)


def slope(dts, errors):
    """Least-squares slope of log(error) against log(dt): the measured order."""
    x, y = np.log(np.asarray(dts, float)), np.log(np.asarray(errors, float))
    return float(np.polyfit(x, y, 1)[0])


# -- the plans: which runs a study makes

# Every step the study uses divides the frame interval (0.02 s), largest first
CANDIDATE_DTS = [2e-2, 1e-2, 5e-3, 4e-3, 2.5e-3, 2e-3, 1e-3, 5e-4, 4e-4, 2.5e-4, 2e-4, 1e-4, 5e-5, 4e-5,
                 2.5e-5, 2e-5, 1e-5, 5e-6]
# The integrators with an error estimate, which -hc_adapt_tol can drive (rk4 has none)
ADAPTIVE = ["implicit", "hybrid", "bdf2", "hybrid_bdf2"]
FIRST_ORDER = ["implicit", "hybrid"]
# a run that takes longer than this (s) is timed once: its own length averages the noise the
# median of repeats is there for
LONG_RUN = 10.0


# A configuration named for its solver solves with it every step: the solver policy (-hc_solver
# auto, the default) would give the stiff steps to its stiff KSP (a Cholesky solve), and the run
# would not measure the solver it is named for
OWN_KSP = ["-hc_solver", "ksp"]
# the paper's step, one linearisation: the default iterates Newton where that step gains energy,
# which makes k sweeps per step up to 20 k
PAPER_STEP = ["-hc_newton_its", 1]


def sor_sweeps(k, omega):
    """The paper's fixed work: its step with k Richardson+SOR sweeps, no residual norm computed."""
    return OWN_KSP + PAPER_STEP + ["-ksp_norm_type", "none", "-ksp_max_it", k, "-pc_sor_omega", omega]


def parts(interval, *divisors):
    """interval / k for each k: steps that divide the interval (1/30 s does not have round ones)."""
    return [interval / k for k in divisors]


@dataclass
class SceneSet:
    """Scenes that share a frame interval, and what the sweep runs on each: the steps of each
    family of configurations (every one divides the interval; an empty list runs none of that
    family) and the rank counts."""
    scenes: list
    reference_dt: float
    explicit_dts: list             # ascending: the sweep stops at the first unstable one
    rk4_dts: list
    implicit_dts: list             # implicit + CG at each of cg_rtols
    cg_rtols: list
    solved_dts: list               # hybrid + SOR to rtol 1e-6 (without its CG fallback), and hybrid + CG
    default_dts: dict              # integrator -> steps, each with its default solver
    sor_dt: float = None           # the step of the full sweeps x omega grid (None: no grid)
    sweeps: list = field(default_factory=list)
    omegas: list = field(default_factory=list)
    side_dts: list = field(default_factory=list)  # other steps, with fewer sweeps and omegas
    side_sweeps: list = field(default_factory=list)
    side_omegas: list = field(default_factory=list)
    ranks: list = field(default_factory=lambda: [1])  # explicit, rk4, the defaults and the adaptive runs run on each
    ranks_dts: dict = None         # the defaults' steps on more than 1 rank (None: default_dts)


@dataclass
class Plan:
    """Which runs a study makes (the default, --quick, --tiny and --large differ only here)."""
    paper: SceneSet                # the paper's scenes and ours like them, a frame every FRAME
    stiff: SceneSet                # stiff cloth, a frame every ANIMATION_FRAME
    adapt_integrators: list        # run with -hc_adapt_tol at each of adapt_tols, -hc_dt the scene's frame interval
    adapt_tols: list
    repeats: int
    fig2_sizes: list
    fig2_frames: dict              # grid side -> frames timed
    order_scene: Scene
    order_dts: dict                # method -> steps
    order_reference_dt: float
    candidate_dts: list = field(default_factory=lambda: list(CANDIDATE_DTS))
    # first-order methods (backward Euler: implicit, hybrid) stop at this tolerance: below it they
    # take about 1e5 substeps per simulated second (the quick study at 1e-4: 54 000 on 0.5 s of
    # the stiff drape, 6.6 s per frame for implicit), which the study cannot afford
    first_order_min_tol: float = 1e-3

    @property
    def sets(self):
        return [s for s in (self.paper, self.stiff) if s.scenes]

    @property
    def scenes(self):
        return [sc for s in self.sets for sc in s.scenes]

    def set_of(self, name):
        """The SceneSet the scene called `name` belongs to."""
        return next(s for s in self.sets if any(sc.name == name for sc in s.scenes))


def scene(name, duration, *overrides, frame=FRAME):
    return Scene(name, f"meshes/{name}.yaml", duration, list(overrides), frame)


def default_plan(args):
    sizes = [10, 32, 64] + ([128] if args.large else [])
    frames = {10: 100, 32: 50, 64: 20, 128: 10}
    A = ANIMATION_FRAME
    return Plan(
        paper=SceneSet(
            scenes=[scene("pendulum", 1.0), scene("drape_32x32", 0.5), scene("flag", 1.0), scene("flag_hem", 1.0)],
            reference_dt=1.25e-5, explicit_dts=[1e-4, 2.5e-4, 5e-4, 1e-3, 2e-3], rk4_dts=[2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3],
            implicit_dts=[1e-3, 5e-3, 2e-2], cg_rtols=[1e-2, 1e-4, 1e-6], solved_dts=[1e-3, 5e-3, 2e-2],
            default_dts={"bdf2": [1e-3, 5e-3, 2e-2], "hybrid_bdf2": [1e-3, 5e-3, 2e-2]},
            sor_dt=5e-3, sweeps=[1, 2, 4, 8, 16, 32], omegas=[1.0, 1.3, 1.6, 1.9],
            side_dts=[1e-3, 2e-2], side_sweeps=[1, 4, 16], side_omegas=[1.0]),
        # the stiff drape's motion is chaotic after about 0.6 s (two RK4 runs at tiny steps part by
        # 1e-3 of its size within 0.2 s there), so it is measured over the half second before
        stiff=SceneSet(
            scenes=[scene("stiff_drape", 0.5, frame=A), scene("stiff_flag", 1.0, frame=A)],
            reference_dt=A / 2000, explicit_dts=parts(A, 400, 200, 100, 50), rk4_dts=parts(A, 400, 200, 100, 50, 25),
            implicit_dts=parts(A, 1, 4, 16), cg_rtols=[1e-2, 1e-4], solved_dts=[],
            default_dts={m: parts(A, 1, 2, 4, 8, 16) for m in ADAPTIVE}, ranks=[1, 2],
            ranks_dts={m: parts(A, 1, 4, 16) for m in ADAPTIVE}),
        adapt_integrators=list(ADAPTIVE), adapt_tols=[1e-1, 1e-2, 1e-3, 1e-4],
        repeats=args.repeats or 3, fig2_sizes=sizes, fig2_frames=frames,
        order_scene=Scene("pendulum_smooth", "meshes/pendulum.yaml", 0.5, ["-hc_kc", 400]),
        order_dts={"explicit": [4e-4, 2e-4, 1e-4, 5e-5], "rk4": [1e-3, 5e-4, 2.5e-4],
                   "implicit": [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5], "hybrid": [2e-3, 1e-3, 5e-4, 2.5e-4],
                   "bdf2": [2e-3, 1e-3, 5e-4, 2.5e-4], "hybrid_bdf2": [2e-3, 1e-3, 5e-4, 2.5e-4]},
        order_reference_dt=1e-5)


def quick_plan(args):
    p = default_plan(args)
    A = ANIMATION_FRAME
    paper = p.paper
    paper.scenes = [scene("pendulum", 1.0), scene("flag_hem", 0.5)]
    paper.explicit_dts, paper.rk4_dts = [2.5e-4, 5e-4, 1e-3], [5e-4, 1e-3, 2e-3]
    paper.implicit_dts, paper.cg_rtols, paper.solved_dts = [5e-3, 2e-2], [1e-2, 1e-6], [5e-3, 2e-2]
    paper.default_dts = {"bdf2": [5e-3, 2e-2], "hybrid_bdf2": [5e-3]}
    paper.sweeps, paper.omegas = [1, 4, 16], [1.0, 1.6]
    paper.side_dts, paper.side_sweeps, paper.side_omegas = [2e-2], [4], [1.0]
    stiff = p.stiff
    stiff.scenes = [scene("stiff_drape", 0.5, frame=A)]
    stiff.reference_dt = A / 1000
    stiff.explicit_dts, stiff.rk4_dts = parts(A, 200, 100), parts(A, 200, 100, 50)
    stiff.implicit_dts, stiff.cg_rtols = parts(A, 16), [1e-2]
    stiff.default_dts = {"implicit": parts(A, 1, 4), "hybrid": parts(A, 1, 4), "bdf2": parts(A, 4, 16), "hybrid_bdf2": parts(A, 16)}
    stiff.ranks_dts = {"implicit": parts(A, 4), "hybrid": parts(A, 1), "bdf2": parts(A, 16), "hybrid_bdf2": parts(A, 16)}
    p.adapt_tols = [1e-2, 1e-4]
    p.repeats = args.repeats or 1
    p.fig2_sizes, p.fig2_frames = [10, 32], {10: 100, 32: 10}
    p.order_scene.duration = 0.2
    p.order_dts = {"explicit": [2e-4, 1e-4, 5e-5], "rk4": [1e-3, 5e-4, 2.5e-4], "implicit": [1e-3, 5e-4, 2.5e-4],
                   "hybrid": [1e-3, 5e-4, 2.5e-4], "bdf2": [1e-3, 5e-4, 2.5e-4], "hybrid_bdf2": [1e-3, 5e-4, 2.5e-4]}
    return p


def tiny_plan(args):
    """A few seconds of runs on a 5x5 pendulum and a 5x5 stiff drape (1 and 2 ranks): the test
    suite's check of the machinery."""
    A = ANIMATION_FRAME
    tiny = Scene("pendulum", "meshes/pendulum.yaml", 0.1, ["-hc_nx", 5, "-hc_ny", 5])
    tiny_stiff = Scene("stiff_drape", "meshes/stiff_drape.yaml", 3 * A, ["-hc_nx", 5, "-hc_ny", 5], A)
    return Plan(paper=SceneSet(scenes=[tiny], reference_dt=1e-4, explicit_dts=[2.5e-4, 5e-4], rk4_dts=[1e-3], implicit_dts=[5e-3],
                               cg_rtols=[1e-6], solved_dts=[5e-3], default_dts={"bdf2": [5e-3]}, sor_dt=5e-3, sweeps=[2], omegas=[1.0]),
                stiff=SceneSet(scenes=[tiny_stiff], reference_dt=A / 400, explicit_dts=parts(A, 200), rk4_dts=parts(A, 100),
                               implicit_dts=[], cg_rtols=[], solved_dts=[], default_dts={"hybrid": parts(A, 4)}, ranks=[1, 2]),
                adapt_integrators=["bdf2"], adapt_tols=[1e-3],
                repeats=1, fig2_sizes=[5], fig2_frames={5: 5},
                order_scene=Scene("pendulum_smooth", "meshes/pendulum.yaml", 0.1, ["-hc_nx", 5, "-hc_ny", 5, "-hc_kc", 400]),
                order_dts={"explicit": [2e-4, 1e-4], "rk4": [1e-3, 5e-4], "implicit": [1e-3, 5e-4], "hybrid": [1e-3, 5e-4],
                           "bdf2": [1e-3, 5e-4], "hybrid_bdf2": [1e-3, 5e-4]},
                order_reference_dt=5e-5)


# the paper's step and SOR, measured as they are: a solve SOR cannot converge is counted, not taken
# on by CG or the policy's stiff KSP
SOR_ALONE = OWN_KSP + PAPER_STEP + ["-hc_ksp_fallback", "none"]


def sweep_configs(scene_set):
    """The configurations of a set's sweep on 1 rank but explicit and rk4 (those stop at their
    stability limit), the integrators' defaults and the adaptive runs."""
    s = scene_set
    configs = []
    for dt in s.implicit_dts:
        configs += [Config("implicit+CG", "implicit", dt, OWN_KSP + ["-ksp_rtol", r], {"rtol": r}) for r in s.cg_rtols]
    grids = ([(s.sor_dt, s.sweeps, s.omegas)] if s.sor_dt else []) + [(d, s.side_sweeps, s.side_omegas) for d in s.side_dts]
    for dt, sweeps, omegas in grids:
        configs += [Config("hybrid+SOR sweeps", "hybrid", dt, sor_sweeps(k, w), {"sweeps": k, "omega": w})
                    for k in sweeps for w in omegas]
    for dt in s.solved_dts:
        configs.append(Config("hybrid+SOR rtol", "hybrid", dt, SOR_ALONE + ["-ksp_rtol", 1e-6], {"rtol": 1e-6}))
        configs.append(Config("hybrid+CG", "hybrid", dt, ["-ksp_type", "cg", "-ksp_rtol", 1e-6], {"rtol": 1e-6}))
    return configs


def default_configs(scene_set, ranks=1):
    """Each integrator of the set's default_dts with its defaults, at each of its steps (on more
    than 1 rank, ranks_dts' steps where the set has them)."""
    steps = scene_set.ranks_dts if ranks > 1 and scene_set.ranks_dts is not None else scene_set.default_dts
    return [Config(m, m, dt, ranks=ranks) for m, dts in steps.items() for dt in dts]


def adaptive_method(integrator):
    """The method label of an integrator's -hc_adapt_tol runs."""
    return f"{integrator} adaptive"


def adaptive_configs(plan, sc, ranks=1):
    """Each adaptive integrator at each tolerance, its substeps chosen below the scene's frame
    interval (-hc_dt, the largest substep)."""
    return [Config(adaptive_method(m), m, sc.frame, ["-hc_adapt_tol", tol], {"tol": tol}, ranks)
            for m in plan.adapt_integrators for tol in plan.adapt_tols
            if m not in FIRST_ORDER or tol >= plan.first_order_min_tol]


FIG2_METHODS = [Config("rk4", "rk4", 0), Config("explicit", "explicit", 0), Config("implicit+CG", "implicit", 0, OWN_KSP),
                Config("hybrid+SOR rtol", "hybrid", 0, SOR_ALONE, {"rtol": 1e-6}),
                Config("hybrid+SOR sweeps", "hybrid", 0, sor_sweeps(4, 1.0), {"sweeps": 4, "omega": 1.0})]
