"""The matrix keeps its pattern across steps (-hc_system_pattern, src/split/split.c): a run whose
implicit set never changes preallocates once; a moving hybrid cloth, whose set changes nearly
every step, preallocates in few of those steps with the superset pattern (the default) and never
in a step whose set did not change; and every pattern gives the exact pattern's trajectory to the
last bit at 1 rank (the extra rows and blocks only add exact zeros), and to 1e-12 at 2 ranks."""
import json
import pickle
import subprocess

import h5py
import numpy as np
import pytest
from hycloth import runs

from conftest import REPO, TIMEOUT

DRIVER = REPO / "tests" / "pattern_driver.py"
MESHES = REPO / "meshes"


def drive(tmp_path, steps, options, patterns):
    out = tmp_path / "pattern.pickle"
    subprocess.run([str(runs.PYTHON), str(DRIVER), str(out), str(steps), json.dumps(options), *patterns], check=True, cwd=tmp_path,
                   timeout=TIMEOUT, env=runs.environment())
    with open(out, "rb") as f:
        return pickle.load(f)


def preallocations(tmp_path, args, ranks=1):
    """(ClothPrealloc count over the run, final positions) of an executable run"""
    result = runs.run([*args, "-hc_output_every", "1000000"], ranks, cwd=tmp_path, output=tmp_path / "run.h5", log_view="lv.py",
                      timeout=TIMEOUT, check=True)
    lv = result.log_view
    count = sum(lv.count("ClothPrealloc", stage) for stage in ("Main Stage", "Cloth first step", "Cloth steps") if stage in lv.stages)
    with h5py.File(tmp_path / "run.h5") as f:
        last = sorted(f["steps"])[-1]
        return count, np.array(f["steps"][last]["position"])


@pytest.mark.parametrize("pattern", ["exact", "superset", "full"])
def test_implicit_integrator_preallocates_once(tmp_path, pattern):
    """every spring implicit in every step: one matrix for the run, whatever the pattern"""
    r = drive(tmp_path, 30, {"hc_nx": 16, "hc_ny": 16, "hc_integrator": "implicit"}, [pattern])[pattern]
    assert r["new"][0] and not any(r["new"][1:]), f"new matrices at steps {[i + 1 for i, n in enumerate(r['new']) if n]}"


def test_stiff_hybrid_all_implicit_preallocates_once(tmp_path):
    """a stiff pendulum where the criterion sends every particle implicit: one preallocation"""
    count, _ = preallocations(tmp_path, ["-options_file_yaml", str(MESHES / "pendulum.yaml"), "-hc_ks", "2500", "-hc_kc", "2500", "-hc_dt",
                                         str(1 / 30), "-hc_steps", "30"])
    assert count == 1


def test_moving_hybrid_keeps_its_pattern(tmp_path):
    """the hanging cloth falling: the exact pattern (a new matrix whenever the implicit springs
    change) rebuilds in nearly every step; the superset one in few, never in a step whose set did
    not change; the trajectories are the same to the last bit"""
    scene = {"options_file_yaml": str(MESHES / "hanging.yaml"), "hc_integrator": "hybrid"}
    r = drive(tmp_path, 100, scene, ["exact", "superset"])
    exact, superset = r["exact"], r["superset"]
    changed = exact["new"][1:]  # the exact pattern is new exactly when the implicit springs changed
    kept = [n for n, c in zip(superset["new"][1:], changed) if c]
    assert sum(changed) >= 80, "the scene should change its implicit set in most steps"
    assert sum(kept) <= 0.25 * sum(changed), f"superset: new matrices in {sum(kept)} of the {sum(changed)} steps whose set changed"
    assert not any(n for n, c in zip(superset["new"][1:], changed) if not c), "a new matrix in a step whose implicit set did not change"
    assert exact["implicit"] == superset["implicit"]
    assert np.array_equal(exact["x"], superset["x"])


@pytest.mark.parametrize("variant", [[], ["-mat_type", "baij"], ["-hc_aij_fill", "false"], ["-mat_type", "sbaij", "-ksp_type", "cg", "-pc_type", "jacobi", "-hc_fallback_pc_type", "jacobi"],
                                     ["-hc_subregion_solve", "local"], ["-hc_system_all_rows"]],
                         ids=["aij", "baij", "nofill", "sbaij", "local", "allrows"])
def test_patterns_agree_with_every_matrix_path(tmp_path, variant):
    """the matrix types, the refill without the AIJ map, the local subregion solves and all rows:
    every pattern ends where the exact one does, and the superset one preallocates less"""
    args = ["-options_file_yaml", str(MESHES / "hanging.yaml"), "-hc_steps", "60", *variant]
    counts, xs = {}, {}
    for pattern in ("exact", "superset", "full"):
        (tmp_path / pattern).mkdir()
        counts[pattern], xs[pattern] = preallocations(tmp_path / pattern, args + ["-hc_system_pattern", pattern])
    for pattern in ("superset", "full"):
        err = np.abs(xs[pattern] - xs["exact"]).max() / np.abs(xs["exact"]).max()
        assert err <= 1e-14, f"{pattern}: {err:.3e} from the exact pattern's positions"
    assert counts["full"] == 1
    if "-hc_system_all_rows" not in variant:
        assert counts["superset"] < counts["exact"] / 3, counts


def test_patterns_agree_on_two_ranks(tmp_path):
    """2 ranks: the superset pattern's rows and springs agree across ranks (no missing entry)"""
    args = ["-options_file_yaml", str(MESHES / "hanging.yaml"), "-hc_steps", "60"]
    counts, xs = {}, {}
    for pattern in ("exact", "superset"):
        (tmp_path / pattern).mkdir()
        counts[pattern], xs[pattern] = preallocations(tmp_path / pattern, args + ["-hc_system_pattern", pattern], ranks=2)
    err = np.abs(xs["superset"] - xs["exact"]).max() / np.abs(xs["exact"]).max()
    assert err <= 1e-12, f"{err:.3e} from the exact pattern's positions"
    assert counts["superset"] < counts["exact"] / 3, counts


@pytest.mark.parametrize("ranks", [2, 3])
def test_parallel_matrix_from_arrays_agrees_with_set_values(tmp_path, ranks):
    """2 and 3 ranks: the parallel AIJ matrix made from the pattern's split arrays (aijfill.c, the
    off-diagonal blocks by global column) gives what MatSetValuesBlocked into a preallocated matrix
    gives, on a hybrid cloth whose pattern changes"""
    args = ["-options_file_yaml", str(MESHES / "hanging.yaml"), "-hc_steps", "60", "-hc_system_pattern", "exact"]
    xs = {}
    for fill in ("true", "false"):
        (tmp_path / fill).mkdir()
        count, xs[fill] = preallocations(tmp_path / fill, args + ["-hc_aij_fill", fill], ranks=ranks)
        assert count > 10, "the scene should make several matrices"
    err = np.abs(xs["true"] - xs["false"]).max() / np.abs(xs["false"]).max()
    assert err <= 1e-12, f"{err:.3e} from the MatSetValuesBlocked matrix's positions"
