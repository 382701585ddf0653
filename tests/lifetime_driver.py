"""The lifetime of what a hycloth.Cloth hands out, for tests/test_python_lifetime.py.

    mpiexec -n R build/venv/bin/python tests/lifetime_driver.py CASE ARGS.json OUT.json [PETSc options]

Runs one case (below) on every rank; rank 0 writes its result to OUT.json. One case per process,
so that a crash fails its own test (a non-zero exit) and leaves pytest running."""
import contextlib
import gc
import json
import os
import sys
import tempfile
import warnings

import petsc4py

petsc4py.init([sys.argv[0]] + sys.argv[4:])

import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

import hycloth  # noqa: E402

COMM = MPI.COMM_WORLD


def view_text(obj):
    """What obj.view() prints, through an ASCII viewer on a file (petsc4py 3.18 has no string
    viewer); the same text on every rank."""
    path = COMM.bcast(tempfile.mkstemp(suffix=".txt")[1] if COMM.rank == 0 else None)
    viewer = PETSc.Viewer().createASCII(path, comm=obj.getComm())
    obj.view(viewer)
    viewer.destroy()
    COMM.barrier()
    text = None
    if COMM.rank == 0:
        with open(path) as f:
            text = f.read()
        os.unlink(path)
    return COMM.bcast(text)


def describe(obj):
    """What a PETSc object says about itself, used in every way a caller might."""
    out = {"class": type(obj).__name__, "type": obj.getType(), "view": view_text(obj)}
    if isinstance(obj, PETSc.Vec):
        out.update(size=obj.getSize(), local=obj.getLocalSize(), norm=obj.norm(), sum=obj.sum())
    elif isinstance(obj, PETSc.Mat):
        ones, y = obj.createVecs()
        ones.set(1.0)
        obj.mult(ones, y)
        out.update(size=list(obj.getSize()), norm=obj.norm(), row_sums=y.norm())
        ones.destroy()
        y.destroy()
    elif isinstance(obj, PETSc.KSP):
        A, _ = obj.getOperators()
        b, x = A.createVecs()
        b.set(1.0)
        x.set(0.0)  # (the cloth's KSP takes a nonzero initial guess)
        obj.solve(b, x)
        out.update(pc=obj.getPC().getType(), rtol=obj.getTolerances()[0], operator_size=list(A.getSize()),
                   reason=int(obj.getConvergedReason()), iterations=obj.getIterationNumber(), solution=x.norm())
        b.destroy()
        x.destroy()
    elif isinstance(obj, PETSc.PC):
        out.update(operator_size=list(obj.getOperators()[0].getSize()))
    return out


def collect():
    gc.collect()
    PETSc.garbage_cleanup(PETSc.COMM_WORLD)


def take(cloth):
    """Everything a caller can keep from a stepped cloth: the KSP, its PC, the matrix, the state
    Vecs, NumPy arrays over a Vec's memory, and the arrays the package copies."""
    kept = {"ksp": cloth.ksp, "matrix": cloth.matrix, "positions": cloth.positions,
            "velocities": cloth.velocities}
    kept["pc"] = kept["ksp"].getPC()
    kept["operator"] = kept["ksp"].getOperators()[0]
    arrays = {"positions.getArray": kept["positions"].getArray(),
              "positions.array_r": kept["positions"].array_r,
              "velocities.getArray(readonly)": kept["velocities"].getArray(readonly=True),
              "get_positions": cloth.get_positions(),
              "get_velocities(gather)": cloth.get_velocities(gather=True)}
    return kept, arrays


def sums(arrays):
    return {k: (None if a is None else [list(a.shape), float(np.sum(a))]) for k, a in arrays.items()}


def kept_after_end(options, steps, end):
    """Keeps every object, ends the cloth (end: "destroy", "with": leaving a with block, or
    "collect": dropping it undestroyed), then uses every object again: after the end, after
    the cloth object is collected, and (the arrays) after the Vecs are dropped too."""
    out = {}
    cloth = hycloth.Cloth(options=options)
    with cloth if end == "with" else contextlib.nullcontext():
        for _ in range(steps):
            cloth.step()
        kept, arrays = take(cloth)
        out["operator_is_matrix"] = kept["operator"].handle == kept["matrix"].handle
        out["before"] = {k: describe(o) for k, o in kept.items()}
        out["arrays_before"] = sums(arrays)
        if end == "destroy":
            cloth.destroy()
    if end != "collect":
        out["cloth_alive"] = cloth._handle.alive
        out["refcounts_ended"] = {k: o.getRefCount() for k, o in kept.items()}
        out["ended"] = {k: describe(o) for k, o in kept.items()}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        del cloth
        collect()
    out["warnings"] = [str(w.category.__name__) for w in caught]
    out["collected"] = {k: describe(o) for k, o in kept.items()}
    out["arrays_collected"] = sums(arrays)
    size = kept["positions"].getSizes()
    del kept
    collect()
    # new Vecs over whatever memory was freed: an array left over a freed Vec would show them
    scribbles = [PETSc.Vec().createMPI(size, comm=PETSc.COMM_WORLD) for _ in range(8)]
    for v in scribbles:
        v.set(1e300)
    out["arrays_without_vecs"] = sums(arrays)
    for v in scribbles:
        v.destroy()
    return out


def matrix_replaced(options, max_steps):
    """A matrix kept while the implicit set changes: it stays the old system, and is no longer
    the cloth's; after destroy() both stay valid."""
    out = {}
    with hycloth.Cloth(options=options) as cloth:
        first = None
        for k in range(max_steps):
            cloth.step()
            current = cloth.matrix
            if first is None:
                if current is not None:
                    first = current
                    out["first_step"] = cloth.step_number
                    out["first_before"] = describe(first)
            elif current is not None and current.handle != first.handle:
                out["replaced_at"] = cloth.step_number
                break
        second = cloth.matrix
        out["first_after_replace"] = describe(first)
        out["cloth_matrix_is_first"] = cloth.matrix is first
        out["cloth_matrix_is_second"] = cloth.matrix is second
        out["ksp_operator_is_second"] = cloth.ksp.getOperators()[0].handle == second.handle
        out["second_before"] = describe(second)
    collect()
    out["first_after_destroy"] = describe(first)
    out["second_after_destroy"] = describe(second)
    return out


CALLS = {
    "step()": lambda c: c.step(), "run()": lambda c: c.run(), "run(2)": lambda c: c.run(2),
    "set_up()": lambda c: c.set_up(), "view()": lambda c: c.view(), "ksp": lambda c: c.ksp,
    "matrix": lambda c: c.matrix, "positions": lambda c: c.positions, "velocities": lambda c: c.velocities,
    "get_positions()": lambda c: c.get_positions(), "get_velocities(gather=True)": lambda c: c.get_velocities(gather=True),
    "input_range": lambda c: c.input_range, "time": lambda c: c.time, "step_number": lambda c: c.step_number,
    "requested_steps": lambda c: c.requested_steps, "integrator": lambda c: c.integrator,
    "particles": lambda c: c.particles, "spring_counts": lambda c: c.spring_counts, "stats()": lambda c: c.stats(),
}


def calls_on(cloth):
    out = {}
    for name, call in CALLS.items():
        try:
            call(cloth)
            out[name] = ["returned", None]
        except Exception as e:  # noqa: BLE001 (what it raised is the result)
            out[name] = [type(e).__name__, str(e)]
    return out


def unusable(options, how):
    """Every method of a Cloth that is destroyed (how="destroyed", after the accessors were all
    used once) or whose set-up failed (how="failed"): what each raises; then destroy(), twice."""
    cloth = hycloth.Cloth(options=options)
    out = {}
    if how == "destroyed":
        cloth.step()
        calls_on(cloth)  # every accessor once, so cached ones are tried too
        cloth.destroy()
    else:
        try:
            cloth.set_up()
        except hycloth.Error as e:
            out["setup_error"] = str(e)
    out["calls"] = calls_on(cloth)
    out["repr"] = repr(cloth)
    cloth.destroy()
    cloth.destroy()
    out["calls_after_destroy"] = calls_on(cloth)
    out["repr_after_destroy"] = repr(cloth)
    return out


def kept_until_exit(options, steps, destroy):
    """Keeps everything until the interpreter exits, in a global and in a reference cycle (so
    that only the last collection, or none, reaches them), with the cloth destroyed or not."""
    cloth = hycloth.Cloth(options=options)
    for _ in range(steps):
        cloth.step()
    kept, arrays = take(cloth)
    cycle = [kept, arrays]
    cycle.append(cycle)
    kept_until_exit.cycle = cycle
    kept_until_exit.globals = (kept["ksp"], kept["positions"], arrays["positions.getArray"])
    if destroy:
        cloth.destroy()
    else:
        kept_until_exit.cloth = cloth
    return {"norm": kept["positions"].norm()}


def state_before_set_up(options):
    """The library's state accessors before ClothSetUp, called on the bindings' handle directly
    (Cloth always sets up first): an error, not a null Vec."""
    from hycloth import _bindings

    handle = _bindings.ClothHandle()
    handle.create(PETSc.COMM_WORLD)
    out = {}
    with hycloth.Cloth(options=options):  # (its options in the database, for set_from_options)
        handle.set_from_options()
        for name in ("positions", "velocities", "natural_positions", "natural_velocities"):
            try:
                getattr(handle, name)()
                out[name] = ["returned", None]
            except hycloth.Error as e:
                out[name] = [type(e).__name__, str(e)]
        out["ksp"] = handle.ksp()  # None: no KSP before set-up
    handle.destroy()
    return out


CASES = {f.__name__: f for f in (kept_after_end, matrix_replaced, unusable, kept_until_exit, state_before_set_up)}


def main():
    case, arguments, out = sys.argv[1], json.loads(open(sys.argv[2]).read()), sys.argv[3]
    warnings.simplefilter("ignore", ResourceWarning)  # kept_until_exit's cloth, on purpose
    result = CASES[case](**arguments)
    if COMM.rank == 0:
        with open(out, "w") as f:
            json.dump(result, f)


if __name__ == "__main__":
    main()
