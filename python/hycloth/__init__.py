"""hycloth from Python.

    hycloth.Cloth(comm=None, options=None, prefix=None)   the solver, stepped from Python (petsc4py, MPI)
    hycloth.Cloth.from_mesh(meshio_mesh, ...)            a cloth of any mesh meshio reads
    hycloth.open("run.h5")                   a run's output file, read with h5py (no MPI)
    python -m hycloth render|plot|info ...   pictures and summaries of an output file
    python -m hycloth export run.h5 --format obj|ply|vtu   its frames for Blender, ParaView, ...
    hycloth.runs.run(args, ranks=2)          the executable run (under mpiexec), its errors and -log_view

Cloth is loaded on first use, so reading and drawing results never starts MPI or PETSc; the
results reader (h5py) is loaded on first use too, so `import hycloth` alone loads nothing (the
`hycloth` console command, hycloth.command, imports it on every rank). See docs/python.md."""

__all__ = ["Cloth", "Error", "Results", "ResultsError", "open"]


def __getattr__(name):
    if name in ("Results", "ResultsError", "open"):
        from . import results
        value = globals()[name] = getattr(results, name)  # found directly from now on
        return value
    if name in ("Cloth", "Error"):
        try:
            from . import cloth
        except ImportError as e:
            if "_bindings" not in str(e):
                raise
            raise ImportError(
                "hycloth's compiled extension (hycloth._bindings) was not found: install the package "
                "with pip (in the repository, scripts/setup does, into build/venv), and use that "
                "environment's interpreter (build/venv/bin/python); docs/python.md, Set-up") from e
        return getattr(cloth, name)
    raise AttributeError(f"module 'hycloth' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
