"""Shared helpers for the pytest tests that run the hycloth executable under mpiexec."""
import os
import re
import signal
import subprocess
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
HYCLOTH = REPO / "build" / "hycloth"
TIMEOUT = 300  # seconds; every run here is meant to take about one

# Open MPI refuses to run as root and to put more ranks than cores without these
os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
os.environ.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
# After MPI_Abort (how a PETSc error ends a run) Open MPI waits this long, 1 s by default, before
# it kills the ranks; the error tests run dozens of failing runs, so don't wait
os.environ.setdefault("OMPI_MCA_odls_base_sigkill_timeout", "0")

# A small cloth and a short run, so that each test takes about a second
SMALL = ["-hc_nx", "8", "-hc_ny", "8", "-hc_steps", "20"]


def hycloth_command(args, ranks=1):
    """The mpiexec command line that runs hycloth with these arguments on `ranks` ranks."""
    return ["mpiexec", "-n", str(ranks), str(HYCLOTH)] + [str(a) for a in args]


def run_hycloth(args, ranks=1, cwd=None, check=True):
    """Runs `mpiexec -n ranks hycloth args` in `cwd` (pass the test's tmp_path: hycloth writes
    hycloth.h5 into its working directory unless told otherwise, so there is no default) and
    returns the CompletedProcess, with text stdout and stderr. With check=True a non-zero exit
    fails the test, showing the program's output."""
    if cwd is None:
        raise ValueError("run_hycloth needs cwd=, e.g. the test's tmp_path")
    proc = subprocess.run(hycloth_command(args, ranks), cwd=cwd, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=TIMEOUT)
    if check:
        assert proc.returncode == 0, (f"{' '.join(proc.args)} exited {proc.returncode}\n"
                                      f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}")
    return proc


def petsc_error_message(text):
    """The message lines of PETSc's error report(s) in `text`, without the "[r]PETSC ERROR: "
    prefixes: the lines between the "Error Message" banner and the "See https://petsc.org" line,
    less PETSc's list of unused options (which repeats options and values from the command line
    and so would let any failure pass for the one under test). A line may start with the end of
    the progress line (rank 0's stdout is a terminal under mpiexec, and that line has no newline
    of its own), so the prefix is looked for anywhere in it."""
    lines, inside = [], False
    for line in text.splitlines():
        m = re.search(r"\[\d+\]PETSC ERROR: ?(.*)", line)
        if not m:
            # Open MPI's MPI_ABORT notice, printed as another rank aborts, can come between the
            # prefix and the rest of the banner line
            inside = inside or bool(re.match(r"-+ Error Message -+", line))
            continue
        body = m.group(1)
        if "Error Message" in body and body.startswith("-"):
            inside = True
        elif body.startswith("See https://petsc.org"):
            inside = False
        elif inside and not body.startswith(("WARNING! There are option(s)", "Option left:")):
            lines.append(body)
    return lines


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
