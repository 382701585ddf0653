"""Messages that blame the right thing. A blow-up says what was measured and what it points to
(src/integrators/blowup.c): effects whose forces can do more work than the bound point to the
input, not the step; an explicit run below the kappa threshold is not told to lower -hc_dt. What
would blow a run up at once for a reason no step size fixes is refused at set-up, naming the
option: a non-finite initial state, a cloth starting inside a collider, a grid spacing double
precision cannot resolve at its origin. -ksp_type preonly with the default nonzero initial guess
is told to add -hc_initial_guess zero. At 1 and 2 ranks where it is cheap."""
import subprocess

import h5py
import pytest

from conftest import REPO, SMALL, petsc_error_message, run_hycloth
from hycloth import runs


def failure(proc):
    text = proc.stdout + proc.stderr
    assert proc.returncode > 0 and "signal" not in text, text
    return " ".join(petsc_error_message(text))


def assert_incomplete(path):
    """No file marked complete: none at all, or one whose `complete` is 0"""
    if path.exists():
        with h5py.File(path, "r") as f:
            assert f.attrs["complete"] == 0


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator, dt", [("hybrid", "1e-3"), ("explicit", "1e-4")])
def test_a_huge_wind_is_blamed_not_the_step(tmp_path, integrator, dt, ranks):
    out = tmp_path / "out.h5"
    proc = run_hycloth(["-hc_integrator", integrator, "-hc_dt", dt, "-hc_effects", "gravity,wind", "-hc_wind_velocity", "0,1e4,0", "-hc_steps", 300,
                        "-hc_output", out], ranks=ranks, cwd=tmp_path, check=False)
    message = failure(proc)
    assert "effects' forces would do" in message and "wind alone" in message and "-hc_wind_" in message, message
    assert "not -hc_dt" in message and "linearised" not in message and "lower -hc_dt" not in message, message
    assert_incomplete(out)


def test_an_ordinary_wind_is_not_blamed(tmp_path):
    """The flag scene's gusting wind runs: the measure does not refuse ordinary forces"""
    run_hycloth(["-options_file_yaml", REPO / "meshes" / "flag.yaml", "-hc_steps", 200, "-hc_output", "none"], cwd=tmp_path)


def test_explicit_below_the_threshold_is_not_told_to_lower_the_step(tmp_path):
    """A cloth released stretched 1.5x with no effects, against a bound of 5% of its energy scale:
    the bound is crossed at a step far inside the stable range (kappa 0.00123), and the message says
    so rather than blaming -hc_dt"""
    proc = run_hycloth(SMALL + ["-hc_integrator", "explicit", "-hc_dt", "1e-4", "-hc_effects", "none", "-hc_pins", "none", "-hc_initial_stretch", 1.5,
                                "-hc_blowup_factor", 0.05, "-hc_steps", 2000, "-hc_output", "none"], cwd=tmp_path, check=False)
    message = failure(proc)
    assert "below 0.2, where explicit integration is stable" in message and "neither -hc_dt nor the forces explain it" in message, message
    assert "-hc_initial_stretch" in message and "lower -hc_dt" not in message, message


def test_the_step_is_still_blamed_when_it_is_the_cause(tmp_path):
    """The explicit blow-up of the default scene (kappa 2.5) keeps its diagnosis and safe step"""
    proc = run_hycloth(["-hc_integrator", "explicit", "-hc_steps", 2000, "-hc_output", "none"], cwd=tmp_path, check=False)
    message = failure(proc)
    assert "with explicit integration" in message and "lower -hc_dt below" in message and "effects' forces" not in message, message


# (id, arguments, what the message must name)
INSIDE = [
    ("sphere", ["-hc_effects", "gravity,sphere", "-hc_sphere_center", "0.5,0,-0.5", "-hc_sphere_radius", 0.3], "-hc_effects sphere"),
    ("box", ["-hc_effects", "gravity,box", "-hc_box_min", "0.2,-0.1,-1", "-hc_box_max", "0.8,0.1,-0.5"], "-hc_effects box"),
    ("plane", ["-hc_effects", "gravity,plane", "-hc_plane_point", "0,0,-0.5"], "-hc_effects plane"),
]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("case", INSIDE, ids=[c[0] for c in INSIDE])
def test_a_cloth_starting_inside_a_collider_is_refused(tmp_path, case, ranks):
    _, args, names = case
    out = tmp_path / "out.h5"
    proc = run_hycloth(SMALL + args + ["-hc_output", out], ranks=ranks, cwd=tmp_path, check=False)
    message = failure(proc)
    assert names in message and "free particles start inside the" in message, message
    count = int(message.split(names + ": ")[1].split()[0])
    assert 0 < count < 64
    assert not out.exists()


def test_a_cloth_resting_within_the_thickness_runs(tmp_path):
    """On the plane exactly (inside its 5 mm thickness, not its body): lifted by the first step"""
    run_hycloth(SMALL + ["-hc_orientation", "horizontal", "-hc_effects", "gravity,plane", "-hc_plane_point", "0,0,-0.002", "-hc_pins", "none",
                         "-hc_output", "none"], cwd=tmp_path)


@pytest.mark.parametrize("ranks", [1, 2])
def test_a_non_finite_initial_state_is_refused(tmp_path, ranks):
    """NaN put into the positions through Python before the first step: the first step refuses it,
    naming the particle, instead of blaming the step for it"""
    script = tmp_path / "nan.py"
    script.write_text(
        "import numpy as np, hycloth\n"
        "from mpi4py import MPI\n"
        "c = hycloth.Cloth(options={'hc_nx': 6, 'hc_ny': 6, 'hc_output': 'none', 'hc_steps': 5})\n"
        "lo, hi = c.input_range\n"
        "with c.positions as x:\n"
        "    if MPI.COMM_WORLD.rank == 0:\n"
        "        x[0] = np.nan\n"
        "try:\n"
        "    c.step()\n"
        "    result = 'NO ERROR'\n"
        "except Exception as e:\n"
        "    result = f'ERROR {e}'\n"
        "# a file per rank: mpiexec may interleave the ranks' stdout within a line\n"
        "open(f'result{MPI.COMM_WORLD.rank}.txt', 'w').write(result)\n"
        "c.destroy()\n")
    proc = subprocess.run(["mpiexec", "-n", str(ranks), str(runs.PYTHON), str(script)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=runs.TIMEOUT, env=runs.environment())
    results = [(tmp_path / f"result{rank}.txt").read_text() for rank in range(ranks)]
    assert all(result.startswith("ERROR") and "The initial state is not finite: 1 particles" in result for result in results), \
        "\n".join(results) + proc.stdout + proc.stderr


# (id, arguments, what the message must name)
PRECISION = [
    ("origin 1e300", ["-hc_origin", "1e300,0,0"], ["-hc_origin", "grid spacing", "cannot resolve"]),
    ("origin 1e11", ["-hc_origin", "0,1e11,0"], ["-hc_origin", "grid spacing", "cannot resolve"]),
    ("width 1e300", ["-hc_width", "1e300"], ["-hc_width 1e+300", "grid spacing", "cannot resolve"]),
    ("width and height 1e300", ["-hc_width", "1e300", "-hc_height", "1e300"], ["-hc_width 1e+300", "-hc_height 1e+300", "overflow"]),
]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("case", PRECISION, ids=[c[0] for c in PRECISION])
def test_coordinates_that_lose_the_spacing_are_refused(tmp_path, case, ranks):
    _, args, words = case
    out = tmp_path / "out.h5"
    proc = run_hycloth(SMALL + args + ["-hc_output", out], ranks=ranks, cwd=tmp_path, check=False)
    message = failure(proc)
    assert all(w in message for w in words), message
    assert not out.exists()


def test_a_cloth_far_from_the_origin_within_precision_runs(tmp_path):
    """1e6 m out, spacing 0.14 m (1.4e-7 of it): allowed, and it hangs as it does at the origin"""
    out = tmp_path / "out.h5"
    run_hycloth(SMALL + ["-hc_origin", "1e6,0,0", "-hc_output", out], cwd=tmp_path)
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 1


@pytest.mark.parametrize("ranks", [1, 2])
def test_preonly_with_the_explicit_guess_names_the_option(tmp_path, ranks):
    out = tmp_path / "out.h5"
    args = SMALL + ["-hc_integrator", "implicit", "-ksp_type", "preonly", "-pc_type", "lu" if ranks == 1 else "cholesky",
                    "-pc_factor_mat_solver_type", "petsc" if ranks == 1 else "mumps", "-hc_output", out]
    message = failure(run_hycloth(args, ranks=ranks, cwd=tmp_path, check=False))
    assert "-ksp_type preonly" in message and "add -hc_initial_guess zero" in message, message
    assert not out.exists()
    run_hycloth(args + ["-hc_initial_guess", "zero"], ranks=ranks, cwd=tmp_path)
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 1


def test_a_preonly_fallback_is_refused(tmp_path):
    """The CG fallback goes on from the failed solve's iterate: preonly cannot (one sweep of
    Richardson + SOR fails, and the fallback is created then)"""
    proc = run_hycloth(SMALL + ["-ksp_type", "richardson", "-ksp_max_it", 1, "-ksp_rtol", 1e-12, "-hc_fallback_ksp_type", "preonly", "-hc_output", "none"],
                       cwd=tmp_path, check=False)
    message = failure(proc)
    assert "-hc_fallback_ksp_type preonly" in message, message
