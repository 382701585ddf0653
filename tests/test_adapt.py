"""-hc_adapt_tol: error-controlled substeps (src/integrators/adapt.c). Each step of -hc_dt is taken
as substeps whose sizes the controller chooses: it keeps the estimated error within the tolerance
against a converged reference, rejects and retries a substep whose estimate, solve or energy check
fails, lands every step (and so every output frame) on its time, records all of it in /stats, and
resumes from a checkpoint bit for bit."""
import math
import re

import h5py
import numpy as np
import pytest
from hycloth.accuracy import Config, Scene, position_error, run

from conftest import REPO, run_hycloth, stopped_run_message

PENDULUM = ["-options_file_yaml", REPO / "meshes" / "pendulum.yaml", "-hc_nx", 6, "-hc_ny", 6]
# the total-energy check's cloth (tests/test_blowup_energy.py): the paper's step gains energy at once
STIFF = ["-hc_nx", 16, "-hc_ny", 16, "-hc_ks", 1e8, "-hc_kc", 1e9, "-hc_dt", 1 / 24, "-hc_pins", "top_left", "-hc_steps", 12, "-hc_output_every", 1]


def error_of(result):
    return " ".join(result.error_message)


def stats_and_frames(path):
    with h5py.File(path) as f:
        return f["stats"][()], sorted(f["steps"][name].attrs["time"] for name in f["steps"])


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["implicit", "hybrid", "bdf2", "hybrid_bdf2", "explicit"])
def test_substeps_land_on_the_steps_and_output_times(tmp_path, integrator, ranks):
    dt, steps, every, tol = 0.02, 10, 2, 1e-3
    out = tmp_path / "run.h5"
    run_hycloth(PENDULUM + ["-hc_integrator", integrator, "-hc_dt", dt, "-hc_steps", steps, "-hc_output_every", every,
                            "-hc_adapt_tol", tol, "-hc_output", out], ranks=ranks, cwd=tmp_path)
    s, frames = stats_and_frames(out)
    assert len(s) == steps
    np.testing.assert_array_equal(s["time"], np.arange(1, steps + 1) * dt)  # as the fixed-step run's clock: step dt
    np.testing.assert_array_equal(frames, np.arange(0, steps + 1, every) * dt)
    # the controller chose smaller substeps than -hc_dt, never larger, each accepted within the tolerance
    assert s["substeps"].sum() > steps and (s["substeps"] >= 1).all()
    assert (s["dt_max"] <= dt * (1 + 1e-12)).all() and (s["dt_min"] > 0).all() and (s["dt_min"] <= s["dt_max"]).all()
    assert (s["error_estimate"] > 0).all() and (s["error_estimate"] <= tol * (1 + 1e-12)).all()
    # the substeps of a step add up to it: at least substeps times the smallest, at most times the largest
    assert (s["substeps"] * s["dt_min"] <= dt * (1 + 1e-9)).all() and (s["substeps"] * s["dt_max"] >= dt * (1 - 1e-9)).all()


def test_a_substep_that_errs_too_much_is_rejected_and_retried(tmp_path):
    """A first substep of 0.05 s from rest is far above a tolerance of 1e-4: rejected, retried smaller"""
    out = tmp_path / "run.h5"
    run_hycloth(PENDULUM + ["-hc_integrator", "bdf2", "-hc_dt", 0.05, "-hc_steps", 4, "-hc_output_every", 4, "-hc_adapt_tol", 1e-4,
                            "-hc_output", out], cwd=tmp_path)
    s, _ = stats_and_frames(out)
    assert s["rejected_substeps"][0] >= 1 and s["dt_max"][0] < 0.05
    assert (s["error_estimate"] <= 1e-4 * (1 + 1e-12)).all()


def test_a_failed_solve_is_retried_smaller(tmp_path):
    """CG held to 3 iterations fails at 0.02 s, and the run stops; under the controller the failed
    substeps are retried smaller, where 3 iterations suffice, and the run ends"""
    args = PENDULUM + ["-hc_integrator", "implicit", "-hc_dt", 0.02, "-hc_steps", 10, "-hc_output_every", 10, "-ksp_max_it", 3]
    message = error_of(run_hycloth(args + ["-hc_output", tmp_path / "fixed.h5"], cwd=tmp_path, check=False))
    assert "the linear solve failed, DIVERGED_ITS after 3 iterations" in message
    out = tmp_path / "adaptive.h5"
    run_hycloth(args + ["-hc_adapt_tol", 1, "-hc_output", out], cwd=tmp_path)
    s, _ = stats_and_frames(out)
    assert len(s) == 10 and s["rejected_substeps"].sum() > 0
    assert (s["ksp_reason"] > 0).all()  # every accepted substep's solve converged


def test_a_substep_that_gains_energy_is_retried_smaller(tmp_path):
    """The paper's single linearisation on the stiff cloth gains energy in its first step and the
    run stops (tests/test_blowup_energy.py); with the controller (a tolerance so loose that the
    estimate never rejects) every such substep is retried smaller, and the run ends: its 12 steps
    all passed the total-energy check, far below what the stopped run had reached"""
    args = STIFF + ["-hc_newton_its", 1]
    message = stopped_run_message(args + ["-hc_output", tmp_path / "fixed.h5"], 1, tmp_path)
    reached = float(re.search(r"rose to ([\d.e+-]+) J", message).group(1))
    out = tmp_path / "run.h5"
    run_hycloth(args + ["-hc_adapt_tol", 1e3, "-hc_output", out], cwd=tmp_path)
    s, _ = stats_and_frames(out)
    assert len(s) == 12 and s["rejected_substeps"].sum() > 0
    assert (s["kinetic_energy"] + s["potential_energy"]).max() < 0.5 * reached


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 6x6 pendulum for 0.5 s by RK4 at 2e-5 s: converged far below the tolerances asked for"""
    return run(Scene("pendulum_6x6", "meshes/pendulum.yaml", 0.5, ["-hc_nx", 6, "-hc_ny", 6]), Config("reference", "rk4", 2e-5),
               tmp_path_factory.mktemp("reference"))


@pytest.mark.parametrize("integrator", ["implicit", "hybrid", "bdf2", "hybrid_bdf2"])
def test_the_error_stays_within_the_tolerance(reference, tmp_path, integrator):
    """The error against the reference (RMS over particles and frames, over the cloth's size) is
    within the tolerance, and falls when the tolerance does"""
    scene = Scene("pendulum_6x6", "meshes/pendulum.yaml", 0.5, ["-hc_nx", 6, "-hc_ny", 6])
    errors = []
    for tol in (1e-2, 1e-3):
        result = run(scene, Config(integrator, integrator, 0.02, ["-hc_adapt_tol", tol]), tmp_path)
        assert result.ok, result.message
        errors.append(position_error(result, reference))
        assert math.isfinite(errors[-1]) and errors[-1] <= tol, (tol, errors)
    assert errors[1] < errors[0]


@pytest.mark.parametrize("ranks", [1, 2])
def test_one_and_two_ranks_agree(tmp_path, ranks):
    """The controller's decisions are collective: 2 ranks take the 1-rank run's substeps, to solver tolerance"""
    args = PENDULUM + ["-hc_integrator", "bdf2", "-hc_dt", 0.02, "-hc_steps", 10, "-hc_output_every", 10, "-hc_adapt_tol", 1e-3, "-ksp_rtol", 1e-12]
    one = run_hycloth(args + ["-hc_output", tmp_path / "one.h5"], ranks=1, cwd=tmp_path).output
    two = run_hycloth(args + ["-hc_output", tmp_path / f"two_{ranks}.h5"], ranks=ranks, cwd=tmp_path).output
    with h5py.File(one) as a, h5py.File(two) as b:
        np.testing.assert_array_equal(a["stats"]["substeps"], b["stats"]["substeps"])
        np.testing.assert_allclose(a["steps/000010/position"][()], b["steps/000010/position"][()], rtol=0, atol=1e-9)


def test_a_resumed_adaptive_run_is_bit_identical(tmp_path):
    """A checkpoint keeps the controller's next substep and past velocities, and bdf2's previous state"""
    args = PENDULUM + ["-hc_integrator", "bdf2", "-hc_dt", 0.02, "-hc_output_every", 5, "-hc_adapt_tol", 1e-3]
    whole = run_hycloth(args + ["-hc_steps", 20, "-hc_output", tmp_path / "whole.h5"], cwd=tmp_path).output
    run_hycloth(args + ["-hc_steps", 10, "-hc_checkpoint", tmp_path / "ck.h5", "-hc_output", tmp_path / "first.h5"], cwd=tmp_path)
    resumed = run_hycloth(args + ["-hc_steps", 20, "-hc_restart", tmp_path / "ck.h5", "-hc_output", tmp_path / "resumed.h5"], cwd=tmp_path).output
    with h5py.File(whole) as a, h5py.File(resumed) as b:
        np.testing.assert_array_equal(a["steps/000020/position"][()], b["steps/000020/position"][()])
        np.testing.assert_array_equal(a["stats"]["substeps"][10:], b["stats"]["substeps"][-10:])


def test_rk4_has_no_estimate(tmp_path):
    message = error_of(run_hycloth(PENDULUM + ["-hc_integrator", "rk4", "-hc_adapt_tol", 1e-3, "-hc_steps", 1,
                                                          "-hc_output", tmp_path / "run.h5"], cwd=tmp_path, check=False))
    assert "-hc_adapt_tol: -hc_integrator rk4 has no error estimate" in message


@pytest.mark.parametrize("option, value, says", [
    ("-hc_adapt_clip", "2,3", "-hc_adapt_clip takes two numbers low,high with 0 < low < 1 < high"),
    ("-hc_adapt_safety", "2", "-hc_adapt_safety and -hc_adapt_reject_safety are at most 1"),
    ("-hc_adapt_tol", "-1", "-hc_adapt_tol"),
    ("-hc_adapt_type", "pid", "-hc_adapt_type must be one of basic; not 'pid'"),
])
def test_bad_controller_options_are_refused_by_name(tmp_path, option, value, says):
    result = run_hycloth(PENDULUM + ["-hc_adapt_tol", 1e-3, option, value, "-hc_steps", 1, "-hc_output", tmp_path / "run.h5"], cwd=tmp_path, check=False)
    assert result.returncode != 0
    assert says in error_of(result)
    assert not (tmp_path / "run.h5").exists()
