"""What the solver is can be seen and chosen (issue 14, item 5): -ksp_view and the other KSP viewers
print; -mat_type sbaij, which PETSc 3.18 cannot sweep with SOR in 3x3 blocks, is refused at set-up
with SOR (the hybrid's solver and the CG fallback's preconditioner) by a message saying what to
give, and runs with what it says."""
import pytest

from conftest import REPO, run_hycloth

STIFF = ["-options_file_yaml", "meshes/stiff_drape.yaml", "-hc_nx", 8, "-hc_ny", 8, "-hc_steps", 3, "-hc_output", "none"]


@pytest.mark.parametrize("extra,shown", [
    ([], "SOR is this run's preconditioner: give -pc_type jacobi, icc, cholesky or gamg"),
    (["-pc_type", "jacobi"], "the CG fallback of a failed solve sweeps SOR: give -hc_fallback_pc_type"),
], ids=["default", "fallback"])
def test_sbaij_with_sor_is_refused_at_set_up(extra, shown):
    result = run_hycloth(STIFF + ["-mat_type", "sbaij"] + extra, cwd=REPO, check=False)
    assert result.returncode != 0
    message = " ".join(result.error_message)
    assert "-mat_type sbaij" in message and shown in message, result.text[-2000:]
    assert "SSOR for block size" not in result.text  # refused before PETSc's own error


@pytest.mark.parametrize("ranks", [1, 2])
def test_sbaij_runs_with_what_the_message_says(ranks):
    run_hycloth(STIFF + ["-mat_type", "sbaij", "-ksp_type", "cg", "-pc_type", "icc" if ranks == 1 else "bjacobi",
                         "-hc_fallback_pc_type", "jacobi"], ranks=ranks, cwd=REPO)


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator,ksp", [("hybrid", "richardson"), ("implicit", "cg")])
def test_ksp_viewers_print(ranks, integrator, ksp):
    """-ksp_view and the other KSP viewers print: the matrix's first creation resets the KSP (its
    size changes), which used to drop the viewers KSPSetFromOptions had made. The step's own KSP
    (-hc_solver ksp); test_solver_policy.py shows them on the stiff KSP's solves."""
    out = run_hycloth(STIFF + ["-hc_integrator", integrator, "-hc_solver", "ksp", "-ksp_view", "-ksp_view_pre", "-ksp_converged_reason",
                               "-ksp_view_final_residual"], ranks=ranks, cwd=REPO).stdout
    assert f"KSP Object: {ranks} MPI process" in out and f"type: {ksp}" in out, out[-3000:]
    assert "Linear solve converged due to" in out and "KSP final norm of residual" in out, out[-3000:]
    # one view per solve, before (-ksp_view_pre) and after (-ksp_view) it
    assert out.count("KSP Object") >= 2 * 3, out[-3000:]
