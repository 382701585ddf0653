"""Runs the cases of cases.py and stores, per case, the positions and velocities after the last
step (or the failure's exit code) in trajectories.npz. Run once, on the code whose behaviour is
the reference: `build/venv/bin/python tests/reference/make_reference.py`."""
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

try:
    from .cases import STEPS, cases
except ImportError:  # run as a script
    from cases import STEPS, cases


def run_case(ranks, args, workdir):
    """(positions, velocities) after STEPS steps in input order, or the exit code of a failed run"""
    out = Path(workdir) / "run.h5"
    result = runs.run([*args, "-hc_steps", STEPS, "-hc_output_every", STEPS, "-hc_progress", "false"], ranks=ranks, cwd=workdir,
                      output=out, timeout=600)
    if result.returncode:
        return result.returncode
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
