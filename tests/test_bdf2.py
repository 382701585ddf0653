"""-hc_integrator bdf2 and hybrid_bdf2 (src/integrators/bdf2.c): the second-order backward
differentiation formula of Choi and Ko, alone and with the paper's criterion choosing the implicit
springs. Its measured order on the smooth case is 2; where a step of it gains energy it is taken
again as backward Euler, so large steps on stiff springs stay stable."""
import h5py
import numpy as np
import pytest
from hycloth.accuracy import Config, Scene, position_error, run, slope

from conftest import REPO, run_hycloth

# the accuracy study's smooth case (python/hycloth/accuracy.py): the pendulum with a compression
# stiffness near its stretch one, 0.5 s
SMOOTH = Scene("pendulum_smooth", "meshes/pendulum.yaml", 0.5, ["-hc_kc", 400])
STEPS = [2e-3, 1e-3, 5e-4]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return run(SMOOTH, Config("reference", "rk4", 1.25e-5), tmp_path_factory.mktemp("reference"))


@pytest.mark.parametrize("integrator", ["bdf2", "hybrid_bdf2"])
def test_the_order_on_the_smooth_case_is_two(reference, tmp_path, integrator):
    results = [run(SMOOTH, Config(integrator, integrator, dt, ["-ksp_rtol", 1e-12]), tmp_path) for dt in STEPS]
    errors = [position_error(r, reference) for r in results]
    assert all(r.ok for r in results) and errors[0] > errors[1] > errors[2] > 0, errors
    assert 1.9 <= slope(STEPS, errors) <= 2.1, errors
    # backward Euler at the same steps is first order and far less accurate
    euler = position_error(run(SMOOTH, Config("implicit", "implicit", STEPS[-1], ["-ksp_rtol", 1e-12]), tmp_path), reference)
    assert errors[-1] < 0.2 * euler
    if integrator == "hybrid_bdf2":
        # the steps cross the criterion: every particle implicit at the largest, none at the
        # smallest, some between; second order throughout, the explicit springs' part too
        fractions = [r.implicit_fraction for r in results]
        assert fractions[0] > 0.5 and fractions[-1] < 0.5 and any(0 < f < 1 for f in fractions), fractions


# the smooth case in a gusting wind, a force that depends on time: BDF2 reads every force at the
# step's end, its time included (read at the start, the order was 0.99)
GUSTS = Scene("pendulum_gusts", "meshes/pendulum.yaml", 0.5,
              ["-hc_kc", 400, "-hc_effects", "gravity,wind", "-hc_wind_velocity", "0,0,3", "-hc_wind_coefficient", 0.5,
               "-hc_wind_gust_amplitude", 0.9, "-hc_wind_gust_frequency", 4, "-hc_wind_implicit", "true"])


def test_the_order_in_a_gusting_wind_is_two(tmp_path):
    reference = run(GUSTS, Config("reference", "rk4", 1.25e-5), tmp_path)
    results = [run(GUSTS, Config("bdf2", "bdf2", dt, ["-ksp_rtol", 1e-12]), tmp_path) for dt in STEPS]
    errors = [position_error(r, reference) for r in results]
    assert all(r.ok for r in results) and errors[0] > errors[1] > errors[2] > 0, errors
    assert 1.9 <= slope(STEPS, errors) <= 2.1, errors


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["bdf2", "hybrid_bdf2"])
def test_a_step_that_gains_energy_falls_back_to_backward_euler(tmp_path, integrator, ranks):
    """The pendulum's stiff compression (k_c = 4000) at 0.02 s: some BDF2 steps would gain energy
    (the run stopped at step 33 before the fallback); they are taken as backward Euler and the run
    ends, its total energy never above the start's"""
    out = tmp_path / "run.h5"
    run_hycloth(["-options_file_yaml", REPO / "meshes" / "pendulum.yaml", "-hc_integrator", integrator, "-hc_dt", 0.02, "-hc_steps", 50,
                 "-hc_output_every", 50, "-hc_output", out], ranks=ranks, cwd=tmp_path)
    with h5py.File(out) as f:
        s = f["stats"][()]
        e0 = f.attrs["initial_kinetic_energy"] + f.attrs["initial_potential_energy"]
    assert len(s) == 50
    assert 0 < s["integrator_fallbacks"].sum() < 25  # some steps, not most
    assert (s["kinetic_energy"] + s["potential_energy"] <= e0 + 1e-9).all()
