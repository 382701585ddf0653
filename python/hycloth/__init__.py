"""hycloth from Python.

    hycloth.Cloth(comm=None, options=None)   the solver, stepped from Python (petsc4py, MPI)
    hycloth.open("run.h5")                   a run's output file, read with h5py (no MPI)
    python -m hycloth render|plot|info ...   pictures and summaries of an output file
    hycloth.runs.run(args, ranks=2)          the executable run (under mpiexec), its errors and -log_view

Cloth is loaded on first use, so reading and drawing results never starts MPI or PETSc.
See docs/python.md."""
import pkgutil

# The compiled extension (hycloth._bindings) is built into <build>/python/hycloth/, apart from
# these sources; with both parent directories on sys.path (scripts/setup's hycloth.pth), this
# makes the package span the two.
__path__ = pkgutil.extend_path(__path__, __name__)

from .results import Results, ResultsError, open  # noqa: E402  (after __path__ is complete)

__all__ = ["Cloth", "Error", "Results", "ResultsError", "open"]


def __getattr__(name):
    if name in ("Cloth", "Error"):
        try:
            from . import cloth
        except ImportError as e:
            if "_bindings" not in str(e):
                raise
            raise ImportError(
                "hycloth's compiled extension (hycloth._bindings) was not found: build it with "
                "scripts/setup (or cmake --build build), and use the interpreter it sets up, "
                "build/venv/bin/python, which finds it through hycloth.pth") from e
        return getattr(cloth, name)
    raise AttributeError(f"module 'hycloth' has no attribute {name!r}")
