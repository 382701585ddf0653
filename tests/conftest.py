"""Shared helpers for the pytest tests that run the hycloth executable under mpiexec. Runs go
through hycloth.runs (python/hycloth/runs.py), the one runner and error parser of the scripts and
the tests; run_hycloth here only fixes the tests' habits (a working directory is required, a
failed run fails the test)."""
import os
import signal
import time

from hycloth import runs
from hycloth.runs import petsc_error_message  # noqa: F401  (the tests import it from here)

REPO = runs.REPO
TIMEOUT = runs.TIMEOUT  # seconds; every run here is meant to take about one

# Open MPI refuses to run as root and to put more ranks than cores without these (hycloth.runs
# sets them for its runs too; the tests' own mpiexec runs of Python drivers inherit them here)
for _name, _value in runs.OPEN_MPI_DEFAULTS.items():
    os.environ.setdefault(_name, _value)
# After MPI_Abort (how a PETSc error ends a run) Open MPI waits this long, 1 s by default, before
# it kills the ranks; the error tests run dozens of failing runs, so don't wait
os.environ.setdefault("OMPI_MCA_odls_base_sigkill_timeout", "0")
# Shared memory and self only, and a singleton that starts no daemon: Open MPI's probing of
# other transports costs about 0.3 s per process here. The whole suite has run with these since
# tests/test_accuracy.py imported scripts/accuracy_runs.py (which set them) at collection
for _name, _value in (("OMPI_MCA_ess_singleton_isolated", "1"), ("OMPI_MCA_pml", "ob1"), ("OMPI_MCA_btl", "self,vader")):
    os.environ.setdefault(_name, _value)

# A small cloth and a short run, so that each test takes about a second
SMALL = ["-hc_nx", "8", "-hc_ny", "8", "-hc_steps", "20"]


def run_hycloth(args, ranks=1, cwd=None, check=True, **kwargs):
    """hycloth.runs.run of `mpiexec -n ranks hycloth args` in `cwd` (pass the test's tmp_path:
    hycloth writes hycloth.h5 into its working directory unless told otherwise, so there is no
    default); returns the runs.Result (returncode, stdout, stderr, output, ...). With check=True
    a non-zero exit fails the test, showing the program's output. Other keywords go to runs.run."""
    if cwd is None:
        raise ValueError("run_hycloth needs cwd=, e.g. the test's tmp_path")
    result = runs.run(args, ranks=ranks, cwd=cwd, **kwargs)
    if check:
        assert result.returncode == 0, result.describe()
    return result


def stopped_run_message(args, ranks, cwd):
    """The error message of a run that must stop: it asserts a non-zero exit, and returns PETSc's
    message joined on one line"""
    proc = run_hycloth(args, ranks=ranks, cwd=cwd, check=False)
    assert proc.returncode != 0, proc.describe()
    return " ".join(petsc_error_message(proc.stdout + proc.stderr))


def h5_str(value):
    """An HDF5 string attribute as str (h5py gives fixed-length strings as bytes)."""
    return value.decode() if isinstance(value, bytes) else str(value)


def session_process_groups(sid):
    """The process groups of the session `sid`: mpiexec's own and those it puts each rank in
    (Open MPI starts every rank in a process group of its own, so killing mpiexec's group alone
    leaves the ranks running and writing)."""
    groups = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                stat = fh.read()
        except OSError:
            continue
        rest = stat[stat.rindex(")") + 2:].split()  # fields after "pid (comm)"
        state, pgrp, session = rest[0], int(rest[2]), int(rest[3])
        if session == sid and state != "Z":
            comm = stat[stat.index("(") + 1:stat.rindex(")")]
            groups.setdefault(pgrp, []).append(comm)
    return groups


def kill_run(proc):
    """SIGKILL a run started with start_new_session=True: the ranks first, then mpiexec, all by
    their process groups, and wait until none is left (so that nothing holds its files)."""
    for pgrp in sorted(session_process_groups(proc.pid), key=lambda g: g == proc.pid):
        try:
            os.killpg(pgrp, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait(timeout=TIMEOUT)
    deadline = time.monotonic() + 30
    while session_process_groups(proc.pid):
        assert time.monotonic() < deadline, session_process_groups(proc.pid)
        time.sleep(0.02)
