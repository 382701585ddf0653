"""hycloth.Cloth driven from Python under mpiexec, for tests/test_python_cloth.py.

    mpiexec -n R build/venv/bin/python tests/python_driver.py SPEC.json OUT.pickle [PETSc options]

SPEC.json: {"scenarios": [[name, {arguments}], ...]}; each scenario below runs in order on every
rank and rank 0 writes {name: result} to OUT.pickle. The pytest process never starts MPI itself
(it launches mpiexec), so every Cloth lives here. PETSc options after the two file names (e.g.
-malloc_debug -malloc_dump) go to PetscInitialize."""
import sys

import petsc4py

petsc4py.init([sys.argv[0]] + sys.argv[3:])

import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

import hycloth  # noqa: E402
from driver_main import drive  # noqa: E402

COMM = MPI.COMM_WORLD


def stepped(options, steps, every):
    """step() `steps` times: positions and velocities gathered in input order every `every`
    steps, the stats of every step, and the views checked against the arrays."""
    out = {"positions": {}, "velocities": {}, "stats": []}

    def record():
        k = cloth.step_number
        out["positions"][k] = cloth.get_positions(gather=True)
        out["velocities"][k] = cloth.get_velocities(gather=True)

    with hycloth.Cloth(options=options) as cloth:
        view = cloth.positions  # taken before any step: a view must follow the state
        view_handle = view.handle
        record()
        for k in range(1, steps + 1):
            cloth.step()
            out["stats"].append(cloth.stats())
            if k % every == 0 or k == steps:
                record()
        out["time"], out["step_number"] = cloth.time, cloth.step_number
        out["particles"], out["spring_counts"] = cloth.particles, cloth.spring_counts
        out["integrator"] = cloth.integrator
        out["view_same_object"] = cloth.positions is view and view.handle == view_handle
        out["view_norm"] = view.norm()
        out["velocity_view_norm"] = cloth.velocities.norm()
        out["view_global_size"] = view.getSize()
        out["view_local_sizes"] = COMM.gather(view.getLocalSize(), root=0)
        # this rank's rows of the input-order array, assembled on rank 0
        pieces = COMM.gather((cloth.input_range, cloth.get_positions()), root=0)
        if COMM.rank == 0:
            out["ranges"] = [r for r, _ in pieces]
            out["assembled"] = np.concatenate([x for _, x in sorted(pieces, key=lambda p: p[0][0])])
        out["ksp_is_same_object"] = cloth.ksp is cloth.ksp
    # a view kept past destroy() holds its own reference: the last state, still valid
    out["after_destroy_view"] = (view.handle == view_handle, view.norm())
    return out


def explicit(options):
    """The explicit integrators have no implicit system: no KSP, no matrix."""
    with hycloth.Cloth(options=options) as cloth:
        cloth.step()
        return {"integrator": cloth.integrator, "ksp": cloth.ksp, "matrix": cloth.matrix,
                "moved": float(np.abs(cloth.get_velocities()).max())}


def run(options, steps=None):
    """run(): the executable's loop, writing -hc_output."""
    with hycloth.Cloth(options=options) as cloth:
        cloth.run(steps)
        return {"step_number": cloth.step_number, "stats": cloth.stats()}


class JacobiPC:
    """A PC of type python: y = D^-1 x, counting its calls."""

    def __init__(self):
        self.setups = self.applies = 0
        self.operators = set()
        self.diagonal = None

    def setUp(self, pc):
        _, P = pc.getOperators()
        self.operators.add(P.handle)
        if self.diagonal is not None:
            self.diagonal.destroy()
        self.diagonal = P.getDiagonal()
        self.diagonal.reciprocal()
        self.setups += 1

    def apply(self, pc, x, y):
        y.pointwiseMult(self.diagonal, x)
        self.applies += 1

    def destroy(self, pc):
        if self.diagonal is not None:
            self.diagonal.destroy()
            self.diagonal = None


def python_pc(options, steps):
    """A Python PC installed on cloth.ksp before the first step; the matrix is rebuilt several
    times in the run (KSPReset each time) and the PC must stay and be used."""
    out = {"matrices": [], "reasons": [], "residuals": [], "iterations": [], "implicit": []}
    with hycloth.Cloth(options=options) as cloth:
        ksp = cloth.ksp
        ksp_handle = ksp.handle
        context = JacobiPC()
        pc = ksp.getPC()
        pc.setType(PETSc.PC.Type.PYTHON)
        pc.setPythonContext(context)
        matrices = []  # holding them keeps each one's address unique
        for _ in range(steps):
            cloth.step()
            s = cloth.stats()
            out["reasons"].append(s["ksp_reason"])
            out["residuals"].append(s["ksp_residual"])
            out["iterations"].append(s["ksp_iterations"])
            out["implicit"].append(s["implicit_particles"])
            a = cloth.matrix
            if a is not None and (not matrices or matrices[-1].handle != a.handle):
                matrices.append(a)
        out["distinct_matrices"] = len(matrices)
        out["operators_seen_by_pc"] = len(context.operators & {a.handle for a in matrices})
        out["setups"], out["applies"] = COMM.allreduce(context.setups, MPI.MAX), COMM.allreduce(context.applies, MPI.MAX)
        out["pc_type_at_end"] = cloth.ksp.getPC().getType()
        out["ksp_same_at_end"] = cloth.ksp is ksp and cloth.ksp.handle == ksp_handle
        out["positions"] = cloth.get_positions(gather=True)
        out["ksp_rtol"] = ksp.getTolerances()[0]
    return out


def monitor(options, steps):
    """A KSP monitor set from Python: every call, with the step it was in."""
    calls = []
    iterations = []
    with hycloth.Cloth(options=options) as cloth:
        cloth.ksp.setMonitor(lambda ksp, it, rnorm: calls.append((cloth.step_number + 1, it, rnorm)))
        for _ in range(steps):
            cloth.step()
            iterations.append(cloth.stats()["ksp_iterations"])
        reasons = cloth.stats()["ksp_reason"]
    return {"calls": calls, "iterations": iterations, "last_reason": reasons}


def callback_error(options):
    """An exception raised in a Python monitor reaches the caller of step() as itself."""
    with hycloth.Cloth(options=options) as cloth:
        def fail(ksp, it, rnorm):
            raise ZeroDivisionError("raised in the monitor")
        cloth.ksp.setMonitor(fail)
        try:
            for _ in range(50):
                cloth.step()
        except ZeroDivisionError as e:
            return {"raised": type(e).__name__, "message": str(e), "step": cloth.step_number}
    return {"raised": None}


def option_error(options):
    """A bad option: hycloth.Error (a petsc4py PETSc.Error) with the library's message, and the
    database as it was before."""
    before = PETSc.Options().getAll()
    try:
        hycloth.Cloth(options=options)
    except hycloth.Error as e:
        return {"type": type(e).__name__, "is_petsc_error": isinstance(e, PETSc.Error), "message": str(e),
                "options_restored": PETSc.Options().getAll() == before}
    return {"type": None}


def options_scope(options, scene):
    """A Cloth's options are in the database while it lives and gone after destroy(), a value
    they replaced put back; a YAML scene goes in where it stands in the dict."""
    db = PETSc.Options()
    db.setValue("hc_ny", "7")  # the user's own, before the cloth
    out = {"before": db.getAll()}
    cloth = hycloth.Cloth(options=options)
    out["particles"] = cloth.particles
    out["during"] = db.getAll()
    cloth.step()
    cloth.destroy()
    out["after"] = db.getAll()
    with hycloth.Cloth(options={"options_file_yaml": scene, "hc_nx": 5, "hc_output": "none"}) as scened:
        out["scene_particles"] = scened.particles
        out["scene_during"] = db.getAll()
    out["scene_after"] = db.getAll()
    db.delValue("hc_ny")
    return out


def leak_loop(options, loops, steps):
    """Create, use every view, step, destroy; -malloc_dump must then find nothing."""
    for _ in range(loops):
        cloth = hycloth.Cloth(options=options)
        cloth.ksp.setMonitor(lambda ksp, it, rnorm: None)
        x, v = cloth.positions, cloth.velocities
        for _ in range(steps):
            cloth.step()
            a = cloth.matrix
        cloth.get_positions(gather=True)
        cloth.get_velocities()
        cloth.destroy()
        del x, v, a
    return {"loops": loops}


def leak_on_purpose(options):
    """A cloth never destroyed: proves -malloc_dump is on (the test expects a dump)."""
    cloth = hycloth.Cloth(options=options)
    cloth.step()
    leak_on_purpose.kept = cloth
    return {}


SCENARIOS = {f.__name__: f for f in (stepped, explicit, run, python_pc, monitor, callback_error, option_error,
                                      options_scope, leak_loop, leak_on_purpose)}


if __name__ == "__main__":
    drive(SCENARIOS, COMM)
