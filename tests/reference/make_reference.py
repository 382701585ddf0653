"""Runs the cases of cases.py and stores, per case, the positions and velocities after the last
step (or the failure's exit code) in trajectories.npz. Run once, on the code whose behaviour is
the reference: `build/venv/bin/python tests/reference/make_reference.py`."""
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cases import REPO, STEPS, cases  # noqa: E402

os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
os.environ.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
os.environ.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")


def run_case(ranks, args, workdir):
    """(positions, velocities) after STEPS steps in input order, or the exit code of a failed run"""
    out = Path(workdir) / "run.h5"
    cmd = ["mpiexec", "-n", str(ranks), str(REPO / "build" / "hycloth"), *args,
           "-hc_steps", str(STEPS), "-hc_output_every", str(STEPS), "-hc_output", str(out), "-hc_progress", "false"]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=600)
    if proc.returncode:
        return proc.returncode
    with h5py.File(out) as f:
        g = f["steps"][f"{STEPS:06d}"]
        return np.array(g["position"]), np.array(g["velocity"])


def main():
    data = {}
    for name, (ranks, args) in cases().items():
        with tempfile.TemporaryDirectory() as tmp:
            result = run_case(ranks, args, tmp)
        if isinstance(result, int):
            data[f"{name}:failed"] = np.array(result)
            print(f"{name}: failed ({result})")
        else:
            data[f"{name}:x"], data[f"{name}:v"] = result
            print(f"{name}: {result[0].shape[0]} particles")
    np.savez_compressed(Path(__file__).resolve().parent / "trajectories.npz", **data)


if __name__ == "__main__":
    main()
