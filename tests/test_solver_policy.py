"""The solver policy, -hc_solver auto (issue 14, src/system/policy.c): the step's own KSP (the
paper's Richardson + SOR for the hybrid) solves a soft scene, the stiff KSP a stiff one; the choice
follows the stated rule (predicted iterations against -hc_solver_its) step by step; a solve that
stagnates switches early and the policy remembers it; every choice reaches the exactly solved
trajectory to its tolerance at 1 and 2 ranks; -hc_view says what was chosen, and -ksp_view shows
the stiff KSP's solves too."""
import h5py
import numpy as np
import pytest
from hycloth import runs

from conftest import REPO, TIMEOUT

KSP, PREDICTED, STAGNATED, REMEMBERED, ASKED = range(5)
STIFF = ["-options_file_yaml", REPO / "meshes" / "stiff_drape.yaml", "-hc_nx", 10, "-hc_ny", 10, "-hc_steps", 15]
SOFT = ["-options_file_yaml", REPO / "meshes" / "drape_25x9.yaml", "-hc_steps", 60]
DIRECT = ["-hc_solver", "stiff", "-hc_stiff_ksp_type", "preonly", "-hc_stiff_pc_type", "cholesky", "-hc_stiff_pc_factor_mat_solver_type", "mumps"]


def run(tmp_path, args, ranks=1, name="run.h5"):
    out = tmp_path / name
    result = runs.run([*args, "-hc_output_every", 1000000, "-hc_progress", "false"], ranks, cwd=tmp_path, output=out, timeout=TIMEOUT, check=True)
    with h5py.File(out) as f:
        last = sorted(f["steps"])[-1]
        return f["stats"][:], np.array(f["steps"][last]["position"]), result.stdout


@pytest.mark.parametrize("integrator", ["hybrid", "implicit"])
def test_soft_scene_keeps_the_steps_own_solver(tmp_path, integrator):
    """The paper's drape at its step: SOR (CG + Jacobi for implicit) converges in a few
    iterations, predicted and measured, and solves every step; the trajectory is that of
    -hc_solver ksp, the solve before the policy, to the last bit"""
    stats, x, _ = run(tmp_path, SOFT + ["-hc_integrator", integrator])
    solved = stats["implicit_particles"] > 0
    assert solved.any()
    assert (stats["solver"][solved] == KSP).all()
    # the rule's prediction is under -hc_solver_its (200), and above what SOR then takes
    assert (stats["solver_estimate"][solved] > 0).all() and (stats["solver_estimate"] <= 200).all()
    assert (stats["ksp_iterations"][solved] <= stats["solver_estimate"][solved]).all()
    _, before, _ = run(tmp_path, SOFT + ["-hc_integrator", integrator, "-hc_solver", "ksp"], name="ksp.h5")
    assert np.array_equal(x, before)


@pytest.mark.parametrize("integrator", ["hybrid", "implicit"])
def test_stiff_scene_goes_to_the_stiff_solver(tmp_path, integrator):
    """The stiff drape at 1/30 s: SOR would take thousands of sweeps, CG + Jacobi hundreds; every step is predicted
    past -hc_solver_its and solved by the stiff KSP (Cholesky at this size: one iteration per
    linearisation, the paper's and those of the steps it would gain energy in)"""
    stats, _, _ = run(tmp_path, STIFF + ["-hc_integrator", integrator])
    assert (stats["solver"] == PREDICTED).all()
    assert (stats["solver_estimate"] > 200).all()  # -hc_solver_its
    assert (stats["ksp_iterations"] == stats["newton_iterations"]).all() and (stats["ksp_fallbacks"] == 0).all()


def test_choice_follows_the_rule_step_by_step(tmp_path):
    """The hanging cloth released stretched by 30%: the prediction falls from about 300 sweeps to
    about 50 as it relaxes. With -hc_solver_its at the median prediction of the run, each step's
    choice is exactly: the stiff KSP when its prediction is above -hc_solver_its"""
    scene = ["-options_file_yaml", REPO / "meshes" / "hanging.yaml", "-hc_initial_stretch", 1.3, "-hc_dt", 0.003, "-hc_steps", 60]
    stats, _, _ = run(tmp_path, scene + ["-hc_solver_its", 1000000])
    estimates = stats["solver_estimate"][stats["implicit_particles"] > 0]
    assert (stats["solver"] == KSP).all() and estimates.max() > 2 * estimates.min()
    bound = int(np.median(estimates))
    stats, _, _ = run(tmp_path, scene + ["-hc_solver_its", bound], name="bound.h5")
    solved = stats["implicit_particles"] > 0
    predicted = stats["solver_estimate"][solved] > bound
    assert predicted.any() and (~predicted).any()
    choice = stats["solver"][solved]
    assert (choice[predicted] == PREDICTED).all()
    # at most the bound: the step's own KSP solves, unless it stagnated (measured past the bound)
    assert np.isin(choice[~predicted], [KSP, STAGNATED, REMEMBERED]).all() and (choice[~predicted] == KSP).any()


def test_stagnation_switches_early_and_is_remembered(tmp_path):
    """SOR relaxed to omega 0.02 converges far slower than the rule predicts for SOR: the first
    step stops it after a few sweeps (measured rate past -hc_solver_its) and the stiff KSP goes on;
    later steps as stiff go to the stiff KSP at once"""
    stats, x, _ = run(tmp_path, SOFT + ["-hc_steps", 20, "-hc_ks", 2000, "-pc_sor_omega", 0.02])
    solved = stats["solver"][stats["implicit_particles"] > 0]
    assert solved[0] == STAGNATED
    assert (np.isin(solved, [STAGNATED, REMEMBERED])).all() and (solved == REMEMBERED).any()
    # stopped early: far fewer iterations than -ksp_max_it (2000), no CG fallback
    assert (stats["ksp_iterations"] < 50).all() and (stats["ksp_fallbacks"] == 0).all()
    _, exact, _ = run(tmp_path, SOFT + ["-hc_steps", 20, "-hc_ks", 2000] + DIRECT, name="direct.h5")
    assert np.abs(x - exact).max() < 1e-6


# two patches stiffer than the cloth around them, each its own implicit subregion (the rest is
# explicit at this step): the rule predicts about 700 SOR sweeps in the left one, few in the right
PATCHES = ["-hc_nx", 24, "-hc_ny", 12, "-hc_steps", 40, "-hc_dt", 2e-4, "-hc_regions", 2,
           "-hc_region1_rect", "1,6,1,6", "-hc_region1_ks", 1e6, "-hc_region1_kc", 1e6,
           "-hc_region2_rect", "14,20,1,6", "-hc_region2_ks", 3e4, "-hc_region2_kc", 3e4, "-hc_subregion_solve", "local"]


@pytest.mark.parametrize("ranks", [1, 2])
def test_local_solve_chooses_per_subregion(tmp_path, ranks):
    """With -hc_subregion_solve local the rule is applied to each subregion's own rows: the stiff
    patch goes to a stiff KSP (a factorisation: no communication inside a rank), the other stays
    on the paper's SOR; the trajectory is the exactly solved one to the solves' tolerance"""
    stats, x, _ = run(tmp_path, PATCHES + ["-ksp_rtol", 1e-10], ranks=ranks)
    assert (stats["subregions"] == 2).all() and (stats["stiff_subregions"] == 1).all()
    assert (stats["solver"] == PREDICTED).all() and (stats["solver_estimate"] > 200).all()
    assert (stats["ksp_iterations"] > 1).any() and (stats["ksp_fallbacks"] == 0).all()
    _, exact, _ = run(tmp_path, PATCHES[:-2] + DIRECT, name="direct.h5")
    assert np.abs(x - exact).max() < 1e-9
    # the rule's bound moved past the stiff patch's prediction: every subregion on SOR, as before the policy
    stats, soft, _ = run(tmp_path, PATCHES + ["-ksp_rtol", 1e-10, "-hc_solver_its", 100000], ranks=ranks, name="soft.h5")
    assert (stats["stiff_subregions"] == 0).all() and (stats["solver"] == KSP).all()
    _, before, _ = run(tmp_path, PATCHES + ["-ksp_rtol", 1e-10, "-hc_solver", "ksp"], ranks=ranks, name="ksp.h5")
    assert np.array_equal(soft, before)


@pytest.mark.parametrize("ranks", [1, 2])
def test_local_stagnation_switches_early_and_is_remembered(tmp_path, ranks):
    """The local solve's SOR stagnating (omega 0.02) stops after a few sweeps; its subregions go on
    by the stiff KSP from there, and later steps as stiff go to it at once, with no CG fallback"""
    scene = SOFT + ["-hc_steps", 20, "-hc_ks", 2000, "-hc_subregion_solve", "local"]
    stats, x, _ = run(tmp_path, scene + ["-pc_sor_omega", 0.02], ranks=ranks)
    solved = stats["solver"][stats["implicit_particles"] > 0]
    assert solved[0] == STAGNATED and (solved == REMEMBERED).any()
    assert np.isin(solved, [STAGNATED, REMEMBERED]).all()
    assert (stats["ksp_iterations"] < 50).all() and (stats["ksp_fallbacks"] == 0).all()
    _, exact, _ = run(tmp_path, scene[:-2] + DIRECT, name="direct.h5")
    assert np.abs(x - exact).max() < 1e-6


CHOICES = {
    "auto": [],
    "ksp": ["-hc_solver", "ksp"],  # SOR, taken on by the CG fallback
    "stiff-direct": ["-hc_solver", "stiff"],
    "stiff-amg": ["-hc_solver", "stiff", "-hc_solver_direct_max", 0],
}


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("choice", CHOICES)
def test_every_choice_reaches_the_exact_trajectory(tmp_path, choice, ranks):
    """Each choice, at rtol 1e-6 (-ksp_rtol: the stiff KSP's too), ends within 1e-4 m (1e-4 of the
    cloth's size) of the exactly solved run (MUMPS Cholesky, 1 rank) after 15 steps of the stiff
    drape"""
    _, exact, _ = run(tmp_path, STIFF + DIRECT, name="direct.h5")
    stats, x, _ = run(tmp_path, STIFF + CHOICES[choice] + ["-ksp_rtol", 1e-6], ranks=ranks)
    assert np.abs(x - exact).max() < 1e-4
    assert (stats["ksp_residual"] < 1e-5).all()


def test_view_says_what_is_chosen_and_ksp_view_shows_the_stiff_solve(tmp_path):
    _, _, out = run(tmp_path, STIFF + ["-hc_steps", 2, "-hc_view", "-ksp_view", "-ksp_converged_reason"])
    assert "solver: auto: the step's own KSP while it is predicted" in out, out[-3000:]
    assert "stiff KSP: sparse Cholesky" in out, out[-3000:]
    # the stiff KSP's solve, shown by -ksp_view: a Cholesky factorisation, once per step
    assert out.count("type: cholesky") >= 2 and "Linear hc_stiff_ solve converged due to" in out, out[-3000:]


def test_cholmod_factors_column_by_column_while_small(tmp_path):
    """The stiff KSP's CHOLMOD switches to supernodal factors at 300 flops per factor entry (its own
    default is 40: with the reference BLAS the column-by-column factorisation is faster up to the
    stiff drape at N = 64); given on the command line, the user's switch wins"""
    _, _, out = run(tmp_path, STIFF + ["-hc_steps", 1, "-ksp_view"])
    assert "Common.supernodal_switch 300." in out, out[-3000:]
    _, _, out = run(tmp_path, STIFF + ["-hc_steps", 1, "-ksp_view", "-hc_stiff_mat_cholmod_supernodal_switch", 40], name="given.h5")
    assert "Common.supernodal_switch 40." in out, out[-3000:]


def test_flags_win(tmp_path):
    """-ksp_type or -pc_type given: the user's solver runs every step (-hc_solver ksp), unless
    -hc_solver says otherwise"""
    stats, _, out = run(tmp_path, STIFF + ["-hc_steps", 3, "-ksp_type", "cg", "-pc_type", "jacobi", "-ksp_max_it", 10000, "-hc_view"])
    assert (stats["solver"] == KSP).all() and "solver: ksp" in out
    stats, _, _ = run(tmp_path, STIFF + ["-hc_steps", 3, "-ksp_type", "cg", "-pc_type", "jacobi", "-hc_solver", "auto"], name="auto.h5")
    assert (stats["solver"] == PREDICTED).all()


def test_a_resumed_run_remembers_what_stagnated(tmp_path):
    """The checkpoint keeps what the policy remembers (the stiffness at which the step's own KSP
    stagnated): resumed at step 10, the run chooses as the uninterrupted one did, step by step, and
    ends bit-identical to it"""
    from test_restart import assert_same_run

    scene = SOFT + ["-hc_ks", 2000, "-pc_sor_omega", 0.02, "-hc_output_every", 5]
    runs.run(scene + ["-hc_steps", 20, "-hc_output", "full.h5"], 1, cwd=tmp_path, timeout=TIMEOUT, check=True)
    runs.run(scene + ["-hc_steps", 10, "-hc_output", "part.h5", "-hc_checkpoint", "ck.h5"], 1, cwd=tmp_path, timeout=TIMEOUT, check=True)
    with h5py.File(tmp_path / "ck.h5") as f:
        assert f.attrs["solver_stagnated_at"] > 0
    runs.run(scene + ["-hc_steps", 20, "-hc_output", "part.h5", "-hc_restart", "ck.h5"], 1, cwd=tmp_path, timeout=TIMEOUT, check=True)
    with h5py.File(tmp_path / "part.h5") as f:
        assert (f["stats"]["solver"][10:] == REMEMBERED).all()
    assert_same_run(tmp_path / "part.h5", tmp_path / "full.h5")


def test_the_iterative_stiff_solver_takes_the_steps_tolerance(tmp_path):
    """CG + ML, the stiff KSP above -hc_solver_direct_max, stops at the step's own rtol (1e-6, or
    -ksp_rtol): docs/tolerance.md found no looser default that keeps every size within 1%"""
    ml = STIFF + ["-hc_steps", 2, "-hc_solver_direct_max", 0, "-ksp_view"]
    stats, _, out = run(tmp_path, ml)
    assert "type: ml" in out and "relative=1e-06," in out, out[-3000:]
    assert (stats["solver"] == PREDICTED).all() and (stats["ksp_residual"] < 1e-6).all()
    stats, _, out = run(tmp_path, ml + ["-ksp_rtol", 1e-9], name="tight.h5")
    assert "relative=1e-09," in out and (stats["ksp_residual"] < 1e-9).all()


def test_the_stiff_solver_changes_kind_as_the_system_grows(tmp_path):
    """The hybrid's implicit region of the paper's drape grows from 118 to over 200 particles in its
    first steps: with -hc_solver_direct_max 450 (150 particles) the stiff KSP factors while the
    system is small, and turns to CG + ML once it has grown past the bound"""
    scene = SOFT + ["-hc_steps", 20, "-hc_solver", "stiff", "-hc_solver_direct_max", 450, "-hc_system_pattern", "exact", "-ksp_view"]
    stats, _, out = run(tmp_path, scene)
    small = stats["implicit_particles"] <= 150
    assert small[0] and not small[-1]
    # -ksp_view shows each solve's KSP: the factorisation while small, ML in every later step
    views = out.split("KSP Object: (hc_stiff_)")[1:]
    assert len(views) == len(stats)
    assert all(("type: cholesky" in v) == bool(k) for v, k in zip(views, small)), [("type: ml" in v, k) for v, k in zip(views, small)]
    assert all("type: ml" in v for v, k in zip(views, small) if not k)
    assert (stats["ksp_residual"] < 1e-6).all()


def test_the_fallback_starts_from_zero_after_an_overflowed_iterate(tmp_path):
    """A stiff KSP whose iterate overflows (Richardson scaled by 1e308): the CG fallback does not
    go on from it (its residual is not finite) but from zero, and converges"""
    stats, x, _ = run(tmp_path, STIFF + ["-hc_steps", 4, "-hc_solver", "stiff", "-hc_solver_direct_max", 0, "-hc_stiff_ksp_type", "richardson",
                                         "-hc_stiff_ksp_richardson_scale", 1e308, "-hc_stiff_pc_type", "none", "-hc_stiff_ksp_max_it", 3])
    assert (stats["ksp_fallbacks"][1:] == 1).all() and (stats["ksp_reason"] > 0).all()
    assert (stats["ksp_residual"] < 1e-6).all() and np.isfinite(x).all()


def petsc_binary_matrices(path):
    """Every AIJ matrix in a PETSc binary file (-ksp_view_mat binary:FILE), as (rows, cols, values)"""
    data, at, out = path.read_bytes(), 0, []
    while at < len(data):
        classid, m, n, nnz = np.frombuffer(data, ">i4", 4, at)
        assert classid == 1211216
        at += 16
        lengths = np.frombuffer(data, ">i4", m, at)
        at += 4 * m
        cols = np.frombuffer(data, ">i4", nnz, at)
        at += 4 * nnz
        vals = np.frombuffer(data, ">f8", nnz, at)
        at += 8 * nnz
        out.append((np.repeat(np.arange(m), lengths), cols, vals))
    return out


@pytest.mark.parametrize("scene", ["flag", "sphere_drape", "tablecloth", "drape_25x9"])
def test_every_effects_matrix_is_symmetric(tmp_path, scene):
    """The stiff KSP factors by Cholesky and iterates by CG, which need a symmetric matrix: the
    implicit wind (flag), the colliders' contacts in the solve (sphere, box) and drag add blocks of
    their own; every matrix of the first steps equals its transpose to round-off"""
    steps, dt = {"flag": (5, 1e-3), "drape_25x9": (5, 0.01)}.get(scene, (40, 0.01))
    stats, _, _ = run(tmp_path, ["-options_file_yaml", REPO / "meshes" / f"{scene}.yaml", "-hc_steps", steps, "-hc_dt", dt,
                                 "-hc_solver", "ksp", "-ksp_view_mat", "binary:A.bin"])
    if scene in ("sphere_drape", "tablecloth"):
        assert stats["contacts"][-1] > 0  # the last matrices are filtered by contacts
    # the file holds the solves since the matrix was last made (a new one resets the viewer)
    matrices = petsc_binary_matrices(tmp_path / "A.bin")
    assert matrices
    for rows, cols, vals in matrices:
        n = int(max(rows.max(), cols.max())) + 1
        key, tkey = rows.astype(np.int64) * n + cols, cols.astype(np.int64) * n + rows
        order, torder = np.argsort(key), np.argsort(tkey)
        assert np.array_equal(key[order], tkey[torder])  # the pattern is symmetric
        assert np.abs(vals[order] - vals[torder]).max() <= 1e-12 * np.abs(vals).max()
