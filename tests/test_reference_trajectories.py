"""A refactor keeps behaviour: every scene of meshes/ under every integrator, and variants through
each path of the step, end 100 steps where the code before the architecture change (issue 12)
ended them, to 1e-12 relative (tests/reference/: the cases, how the reference was made, and the
stored positions and velocities). A case that failed then (explicit blow-ups) must fail alike."""
from pathlib import Path

import numpy as np
import pytest

from reference import default_step
from reference.cases import cases
from reference.make_reference import run_case

REFERENCE = np.load(Path(__file__).resolve().parent / "reference" / "trajectories.npz")
CASES = cases()
# the default step, where the work done on the cloth decides whether a step is iterated (tests/reference/default_step.py)
DEFAULT_STEP = np.load(Path(__file__).resolve().parent / "reference" / "default_step.npz")
DEFAULT_CASES = default_step.cases()


@pytest.mark.parametrize("name", sorted(CASES))
def test_trajectory_unchanged(name, tmp_path):
    ranks, args = CASES[name]
    result = run_case(ranks, args, tmp_path)
    if f"{name}:failed" in REFERENCE:
        assert isinstance(result, int) and result == int(REFERENCE[f"{name}:failed"]), \
            f"{name}: the reference run failed with exit {int(REFERENCE[f'{name}:failed'])}, this one gave {result!r}"
        return
    assert not isinstance(result, int), f"{name}: the run failed with exit {result}; the reference ran"
    for label, now, ref in (("positions", result[0], REFERENCE[f"{name}:x"]), ("velocities", result[1], REFERENCE[f"{name}:v"])):
        scale = max(np.abs(ref).max(), 1e-300)
        err = np.abs(now - ref).max() / scale
        assert err <= 1e-12, f"{name}: {label} differ from the reference by {err:.3e} relative"


@pytest.mark.parametrize("name", sorted(DEFAULT_CASES))
def test_default_step_trajectory_unchanged(name, tmp_path):
    """The substeps of -hc_adapt_tol (issue 16) left the fixed step as it was: a first version
    measured the end energies after the work, changed X's state, and so measured the power at the
    next step's start again; the wind runs' Newton decisions changed and their trajectories moved by
    0.57 of the cloth's size in 60 steps"""
    ranks, args = DEFAULT_CASES[name]
    result = run_case(ranks, args, tmp_path)
    assert not isinstance(result, int), f"{name}: the run failed with exit {result}"
    for label, now, ref in (("positions", result[0], DEFAULT_STEP[f"{name}:x"]), ("velocities", result[1], DEFAULT_STEP[f"{name}:v"])):
        err = np.abs(now - ref).max() / max(np.abs(ref).max(), 1e-300)
        assert err <= 1e-12, f"{name}: {label} differ from the reference by {err:.3e} relative"
