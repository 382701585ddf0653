"""-pc_type hcmcsor (src/system/mcsor.c), the multicolour block SOR that stays Gauss-Seidel across
ranks: its iteration count to a tolerance is the same on 1, 2 and 4 ranks where PETSc's SOR (block
Jacobi between ranks) grows; it solves the same systems (trajectories agree with the default
solver's to the solver tolerance); it refuses matrices it cannot sweep and bad option values."""
import re

import numpy as np
import pytest

from conftest import REPO, run_hycloth

HANGING = ["-options_file_yaml", str(REPO / "meshes" / "hanging.yaml"), "-hc_output", "none"]
RICHARDSON = ["-ksp_type", "richardson", "-ksp_rtol", "1e-8", "-ksp_max_it", "5000", "-ksp_converged_reason"]


def iterations(result):
    """The KSP iterations of each solve, from -ksp_converged_reason"""
    its = [int(m.group(1)) for m in re.finditer(r"Linear solve converged due to \w+ iterations (\d+)", result.stdout)]
    assert its, result.describe()
    return its


def run_counts(tmp_path, pc, ranks, extra=()):
    return iterations(run_hycloth(HANGING + RICHARDSON + ["-pc_type", pc, *extra], ranks=ranks, cwd=tmp_path))


def test_iterations_do_not_depend_on_the_rank_count(tmp_path):
    # the paper's scene at a step 4x the scene's, where the system couples across ranks enough
    # for PETSc's block-Jacobi-between-ranks SOR to lose sweeps
    extra = ["-hc_dt", "4e-3", "-hc_steps", "4"]
    mc = {n: run_counts(tmp_path, "hcmcsor", n, extra) for n in (1, 2, 4)}
    sor = {n: run_counts(tmp_path, "sor", n, extra) for n in (1, 4)}
    for n in (2, 4):
        assert len(mc[n]) == len(mc[1]) and max(abs(a - b) for a, b in zip(mc[n], mc[1])) <= 1, mc
    assert sum(sor[4]) > sum(sor[1]), sor  # PETSc's SOR needs more sweeps on more ranks


def test_iterations_at_the_scenes_step(tmp_path):
    # the scene as it is (h = 1e-3): a handful of steps, 1, 2 and 4 ranks
    mc = {n: run_counts(tmp_path, "hcmcsor", n, ["-hc_steps", "6"]) for n in (1, 2, 4)}
    for n in (2, 4):
        assert max(abs(a - b) for a, b in zip(mc[n], mc[1])) <= 1, mc


@pytest.mark.parametrize("ranks", [1, 2])
def test_trajectory_agrees_with_the_default_solver(tmp_path, ranks):
    common = ["-options_file_yaml", str(REPO / "meshes" / "hanging.yaml"), "-hc_steps", "40", "-hc_output_every", "40", "-ksp_rtol", "1e-10"]
    ref = run_hycloth(common + ["-hc_output", str(tmp_path / "sor.h5")], ranks=ranks, cwd=tmp_path, output=tmp_path / "sor.h5")
    mc = run_hycloth(common + ["-pc_type", "hcmcsor", "-hc_output", str(tmp_path / "mc.h5")], ranks=ranks, cwd=tmp_path, output=tmp_path / "mc.h5")
    x_ref, x_mc, x0 = ref.results.positions(), mc.results.positions(), ref.results.positions(ref.results.steps[0])
    ref.close()
    mc.close()
    moved = np.abs(x_ref - x0).max()
    assert moved > 1e-3  # the cloth moved: the comparison means something
    assert np.abs(x_mc - x_ref).max() < 1e-8, np.abs(x_mc - x_ref).max()


def test_symmetric_sweep_preconditions_cg(tmp_path):
    its = iterations(run_hycloth(HANGING + ["-hc_steps", "3", "-ksp_type", "cg", "-pc_type", "hcmcsor", "-pc_hcmcsor_symmetric", "-ksp_rtol", "1e-8",
                                            "-ksp_converged_reason"], ranks=2, cwd=tmp_path))
    sweeps = run_counts(tmp_path, "hcmcsor", 2, ["-hc_steps", "3"])
    assert all(c < s / 2 for c, s in zip(its, sweeps)), (its, sweeps)


def test_baij_sweeps_as_aij(tmp_path):
    aij = run_counts(tmp_path, "hcmcsor", 2, ["-hc_steps", "4"])
    baij = run_counts(tmp_path, "hcmcsor", 2, ["-hc_steps", "4", "-mat_type", "baij"])
    assert aij == baij


def test_view_names_the_preconditioner(tmp_path):
    out = run_hycloth(HANGING + ["-hc_steps", "1", "-pc_type", "hcmcsor", "-pc_hcmcsor_omega", "1.3", "-hc_view"], cwd=tmp_path).stdout
    assert "type: hcmcsor" in out and "omega = 1.3" in out, out


@pytest.mark.parametrize("args, words", [
    (["-mat_type", "sbaij", "-hc_ksp_fallback", "none"], ["-mat_type", "sbaij", "hcmcsor"]),  # (the fallback's SOR is refused first otherwise)
    (["-pc_hcmcsor_omega", "2.5"], ["-pc_hcmcsor_omega", "2.5"]),
    (["-pc_hcmcsor_its", "0"], ["-pc_hcmcsor_its"]),
    (["-pc_hcmcsor_coloring", "rainbow"], ["-pc_hcmcsor_coloring", "rainbow"]),
])
def test_refusals_name_the_option(tmp_path, args, words):
    result = run_hycloth(HANGING + ["-hc_steps", "2", "-pc_type", "hcmcsor", *args], cwd=tmp_path, check=False)
    assert result.returncode != 0
    message = " ".join(result.error_message) if result.error_message else result.text
    for w in words:
        assert w in message, message
