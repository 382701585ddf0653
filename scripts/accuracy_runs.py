"""The machinery of the accuracy study (scripts/accuracy.py): run hycloth on a scene with one
configuration, read its HDF5 output, and measure it against a reference run.

A run writes a frame every FRAME seconds (so every step size used divides FRAME, and runs at
different steps share their frame times); its cost is the sum of the /stats wall_seconds (the
steps only: set-up and output are left out), the median over repeated runs."""
import fcntl
import math
import os
import shutil
import statistics
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import hycloth

REPO = Path(__file__).resolve().parent.parent
HYCLOTH = REPO / "build" / "hycloth"
FRAME = 0.02  # seconds between output frames: 50 frames per second
GRAVITY = 9.81
# A run whose kinetic energy passes this times the cloth's energy scale stops as blown up. The
# default, 10, let explicit runs at 64x64 whose energy had grown from 0 to 5 times the scale pass as
# stable; the true motion of every scene here stays below half the scale (the CSV's kinetic_peak)
BLOWUP_FACTOR = 1
RUN_TIMEOUT = 900  # seconds; a run that takes longer counts as failed rather than stalling the study

BUILD_LOCK = "/tmp/hycloth-build.lock"  # held by whoever rebuilds build/ (flock ... ninja)

# Open MPI refuses to run as root without the first two. The runs are 1 rank, started without
# mpiexec: the others keep the singleton from starting a daemon and probing network transports,
# which costs about 0.3 s per process here and does not touch the steps' time
for _name, _value in (("OMPI_ALLOW_RUN_AS_ROOT", "1"), ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
                      ("OMPI_MCA_ess_singleton_isolated", "1"), ("OMPI_MCA_pml", "ob1"), ("OMPI_MCA_btl", "self,vader")):
    os.environ.setdefault(_name, _value)

executable = HYCLOTH  # what launch() runs: build/hycloth, or a snapshot of it (snapshot_build)


def snapshot_build(directory):
    """Copies build/hycloth and its library into `directory` (under the build lock, so never a
    half-written file) and runs those from now on: a rebuild of build/ during a long study then
    neither breaks its runs nor mixes two builds in one table."""
    global executable
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with open(BUILD_LOCK, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_SH)
        for name in ("hycloth", "libhycloth.so"):
            shutil.copy2(HYCLOTH.parent / name, directory / name)
    # the executable's RUNPATH names build/; LD_LIBRARY_PATH comes first
    os.environ["LD_LIBRARY_PATH"] = f"{directory}:{os.environ['LD_LIBRARY_PATH']}" if os.environ.get("LD_LIBRARY_PATH") else str(directory)
    executable = directory / "hycloth"


@dataclass
class Scene:
    """A scene file plus overrides, simulated for `duration` seconds."""
    name: str
    yaml: str                      # path from the repository's top directory
    duration: float
    overrides: list = field(default_factory=list)

    def args(self):
        return ["-options_file_yaml", str(REPO / self.yaml)] + [str(a) for a in self.overrides]


@dataclass
class Config:
    """One way to step a scene: an integrator, a step and the linear solver's flags.
    `method` names the curve it belongs to; `params` are the knobs shown in tables."""
    method: str
    integrator: str
    dt: float
    solver: list = field(default_factory=list)
    params: dict = field(default_factory=dict)

    def label(self):
        knobs = " ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in self.params.items())
        return f"{self.method} dt {self.dt:g}" + (f" {knobs}" if knobs else "")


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
        return self.wall / round(self.simulated / FRAME)

    def per_step(self):
        return self.wall / self.steps


def steps_per(interval, dt):
    """interval / dt as an integer; the study only uses steps that divide the interval."""
    n = round(interval / dt)
    if n < 1 or abs(n * dt - interval) > 1e-9 * interval:
        raise ValueError(f"step {dt:g} s does not divide {interval:g} s")
    return n


def error_line(text):
    """PETSc's error message (its class, then the text, e.g. the blow-up report) on one line, for the CSV."""
    lines, inside = [], False
    for line in text.splitlines():
        if "PETSC ERROR:" not in line:
            continue
        body = line.split("PETSC ERROR:", 1)[1].strip()
        if "Error Message" in body:
            inside = True
        elif body.startswith("See https://petsc.org"):
            break
        elif inside and body:
            lines.append(body)
    return ": ".join(lines) or (text.strip().splitlines()[-1] if text.strip() else "")


def launch(scene, config, output, frames=True):
    """One hycloth process; returns (exit code, error message). Without frames only the first
    and the last step are written (a timing repeat: the output is not timed, but it costs)."""
    steps = steps_per(scene.duration, config.dt)
    args = [str(executable), *scene.args(), "-hc_integrator", config.integrator, "-hc_dt", repr(config.dt),
            "-hc_steps", str(steps), "-hc_output_every", str(steps_per(FRAME, config.dt) if frames else steps),
            "-hc_output", str(output), "-hc_ksp_fail", "warn", "-hc_blowup_factor", str(BLOWUP_FACTOR),
            *[str(a) for a in config.solver]]
    try:
        proc = subprocess.run(args, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:
        return -1, f"timed out after {RUN_TIMEOUT} s"
    return proc.returncode, "" if proc.returncode == 0 else error_line(proc.stderr + proc.stdout)


def read(path, ok, message, steps, dt):
    with hycloth.open(path, allow_incomplete=True) as r:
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
        return Run(ok=ok and r.complete, message=message, steps=steps, steps_done=len(stats), dt=dt,
                   times=times, positions=positions, energies=energies, walls=[float(stats["wall_seconds"].sum())],
                   implicit_fraction=float(stats["implicit_particles"].mean() / free) if len(stats) else math.nan,
                   ksp_iterations=float(stats["ksp_iterations"].mean()) if len(stats) else math.nan,
                   ksp_failures=int((stats["ksp_reason"] < 0).sum()) if len(stats) else 0,
                   size=size, energy_scale=float(mesh.mass.sum() * GRAVITY * size),
                   kinetic_peak=float(stats["kinetic_energy"].max() / (mesh.mass.sum() * GRAVITY * size)) if len(stats) else math.nan)


def run(scene, config, work, repeats=1):
    """Runs `config` on `scene` `repeats` times (only once if it fails) in the directory `work`;
    the frames come from the first run, the cost is the median over all of them."""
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
                       np.zeros((0, 0, 3)), np.zeros(0), [], math.nan, math.nan, 0, math.nan, math.nan)
        result = read(output, code == 0, message, steps, config.dt)
        walls += result.walls
        first = first or result
        output.unlink()
        if not result.ok:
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
