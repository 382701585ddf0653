"""The effects a scene can name: their Jacobians, small analytic cases, colliders never
penetrated, and an effect not named costs nothing."""
import math

import h5py
import numpy as np
import pytest

from conftest import run_hycloth, petsc_error_message


def run(tmp_path, name, args, ranks=1):
    result = run_hycloth(args, ranks, tmp_path, output=tmp_path / f"{name}.h5")
    return h5py.File(result.output, "r"), result


def frames(f, dataset="position"):
    return [f["steps"][k][dataset][:] for k in sorted(f["steps"])]


@pytest.mark.parametrize("ranks", [1, 2])
def test_effect_jacobians_match_finite_differences(tmp_path, ranks):
    # moving pins and a stretched start give every particle a different relative wind
    proc = run_hycloth(["-hc_effects", "gravity,drag,wind", "-hc_wind_implicit", "-hc_initial_stretch", "0.9",
                        "-hc_pin_velocity", "0.3,0.2,0.1", "-hc_nx", "6", "-hc_ny", "5", "-hc_steps", "1",
                        "-hc_output", "none", "-hc_test_jacobian"], ranks=ranks, cwd=tmp_path)
    line = next(l for l in proc.stdout.splitlines() if l.startswith("Effects' Jacobian test"))
    assert float(line.rsplit(":", 1)[1]) < 1e-6, line


@pytest.mark.parametrize("integrator", ["explicit", "implicit", "hybrid"])
def test_linear_drag_reaches_the_terminal_velocity(tmp_path, integrator):
    # free cloth, no springs stretched: every particle falls at g/c after many 1/c times
    f, _ = run(tmp_path, integrator, ["-hc_effects", "gravity,drag", "-hc_drag_coefficient", "2", "-hc_pins", "none",
                                      "-hc_nx", "4", "-hc_ny", "4", "-hc_dt", "5e-4", "-hc_steps", "6000",
                                      "-hc_output_every", "6000", "-hc_integrator", integrator])
    vz = f["steps/006000/velocity"][:, 2]
    assert np.allclose(vz, -9.81 / 2, rtol=0.01), vz


@pytest.mark.parametrize("ranks", [1, 2])
def test_cloth_comes_to_rest_on_the_ground(tmp_path, ranks):
    # a horizontal cloth dropped from 10 cm: it lies on the plane at its thickness, at rest
    f, _ = run(tmp_path, "ground", ["-hc_effects", "gravity,plane", "-hc_plane_point", "0,0,-0.1", "-hc_pins", "none",
                                    "-hc_orientation", "horizontal", "-hc_nx", "8", "-hc_ny", "8", "-hc_kd", "0.05",
                                    "-hc_dt", "1e-3", "-hc_steps", "1500", "-hc_output_every", "50"], ranks)
    last = sorted(f["steps"])[-1]
    z, v = f["steps"][last]["position"][:, 2], f["steps"][last]["velocity"][:]
    assert np.allclose(z, -0.1 + 0.005, atol=1e-6)
    assert np.abs(v).max() < 1e-6
    assert min(x[:, 2].min() for x in frames(f)) >= -0.095 - 1e-12  # never below the thickness


@pytest.mark.parametrize("contact", ["solve", "project"])
@pytest.mark.parametrize("mu, slides", [(0.2, True), (0.5, False)])
def test_coulomb_friction_on_an_incline(tmp_path, mu, slides, contact):
    # tilting gravity by 15 degrees over a level ground is the same as an incline: tan 15 = 0.268;
    # in the solve (src/contact/constraints.c; depth 0: every step, however shallow) the particles slide, or stick
    # as a constraint; projected, friction acts after the step
    theta = math.radians(15)
    g = 9.81
    gravity = f"{g * math.sin(theta)},0,{-g * math.cos(theta)}"
    steps, dt = 1000, 1e-3
    f, _ = run(tmp_path, f"incline{mu}", ["-hc_effects", "gravity,plane", "-hc_gravity", gravity, "-hc_plane_point", "0,0,-0.005",
                                          "-hc_plane_friction", str(mu), "-hc_pins", "none", "-hc_orientation", "horizontal",
                                          "-hc_nx", "3", "-hc_ny", "3", "-hc_width", "0.1", "-hc_height", "0.1", "-hc_ks", "500",
                                          "-hc_kc", "500", "-hc_dt", str(dt), "-hc_steps", str(steps), "-hc_output_every", str(steps),
                                          "-hc_integrator", "implicit", "-hc_contact", contact, "-hc_contact_depth", 0])
    travel = (f[f"steps/{steps:06d}/position"][:, 0] - f["steps/000000/position"][:, 0]).mean()
    t = steps * dt
    assert (f["stats"]["contacts"][-1] == 9) == (contact == "solve")
    if slides:
        expected = 0.5 * g * (math.sin(theta) - mu * math.cos(theta)) * t * t
        assert travel == pytest.approx(expected, rel=0.02)
    else:
        assert abs(travel) < 1e-9


@pytest.mark.parametrize("ranks", [1, 2])
def test_sphere_drape_never_penetrates(tmp_path, ranks):
    f, _ = run(tmp_path, "sphere", ["-hc_effects", "gravity,sphere", "-hc_pins", "none", "-hc_orientation", "horizontal",
                                    "-hc_origin", "0,-0.5,0", "-hc_sphere_center", "0.5,0,-0.5", "-hc_sphere_radius", "0.25",
                                    "-hc_nx", "20", "-hc_ny", "20", "-hc_steps", "1500", "-hc_output_every", "25"], ranks)
    closest = min(np.linalg.norm(x - [0.5, 0, -0.5], axis=1).min() for x in frames(f))
    assert closest >= 0.25 + 0.005 - 1e-12
    assert frames(f)[-1][:, 2].min() < -0.6  # it did drape over the sphere


@pytest.mark.parametrize("ranks", [1, 2])
def test_tablecloth_stays_out_of_the_table(tmp_path, ranks):
    lo, hi = np.array([0.25, 0.25, -1.0]), np.array([0.75, 0.75, -0.3])
    f, _ = run(tmp_path, "table", ["-hc_effects", "gravity,box", "-hc_pins", "none", "-hc_orientation", "horizontal",
                                   "-hc_box_min", "0.25,0.25,-1", "-hc_box_max", "0.75,0.75,-0.3", "-hc_nx", "20", "-hc_ny", "20",
                                   "-hc_steps", "1500", "-hc_output_every", "25"], ranks)
    for x in frames(f):
        inside = np.all((x > lo - 0.005 + 1e-9) & (x < hi + 0.005 - 1e-9), axis=1)
        assert not inside.any()
    last = frames(f)[-1]
    assert last[:, 2].min() < -0.5  # the corners hang over the edges


def test_an_effect_not_named_costs_nothing(tmp_path):
    named = run_hycloth(["-hc_effects", "gravity,wind", "-hc_steps", "5", "-hc_output", "none", "-log_view"], cwd=tmp_path).stdout
    unnamed = run_hycloth(["-hc_effects", "gravity", "-hc_steps", "5", "-hc_output", "none", "-log_view"], cwd=tmp_path).stdout
    assert "ClothEffect_wind" in named and "ClothEffect_gravity" in named
    assert "ClothEffect_wind" not in unnamed and "ClothEffect_gravity" in unnamed
    # and its options, given anyway, are reported unused
    warned = run_hycloth(["-hc_effects", "gravity", "-hc_wind_velocity", "1,0,0", "-hc_steps", "2", "-hc_output", "none"], cwd=tmp_path).stdout
    assert "option -hc_wind_velocity 1,0,0 was set but never used" in warned


@pytest.mark.parametrize("args, option", [
    (["-hc_effects", "gravity,drag", "-hc_drag_coefficient", "-1"], "-hc_drag_coefficient"),
    (["-hc_effects", "wind", "-hc_wind_velocity", "1,2"], "-hc_wind_velocity"),
    (["-hc_effects", "wind", "-hc_wind_coefficient", "nan"], "-hc_wind_coefficient"),
    (["-hc_effects", "plane", "-hc_plane_normal", "0,0,0"], "-hc_plane_normal"),
    (["-hc_effects", "plane", "-hc_plane_friction", "-0.1"], "-hc_plane_friction"),
    (["-hc_effects", "sphere", "-hc_sphere_radius", "0"], "-hc_sphere_radius"),
    (["-hc_effects", "box", "-hc_box_min", "1,0,0", "-hc_box_max", "0,1,1"], "-hc_box_min"),
    (["-hc_effects", "gravity,gravity"], "-hc_effects"),
])
def test_bad_effect_options_are_named(tmp_path, args, option):
    proc = run_hycloth(args + ["-hc_output", tmp_path / "x.h5", "-hc_steps", "2"], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert any(option in line for line in petsc_error_message(proc.stdout + proc.stderr)), proc.stderr
    assert not (tmp_path / "x.h5").exists()


def test_rk4_integrates_gusting_wind_to_fourth_order(tmp_path):
    """A flag in a wind gusting at 5 Hz: RK4's stages must see their own times (t + h/2, t + h),
    or the time-dependent force is integrated to first order only (it was: slopes 0.99 and 1.06).
    k_c = k_s, so that no spring law has a kink, which would cost orders of its own."""
    args = ["-hc_nx", 4, "-hc_ny", 4, "-hc_pins", "left", "-hc_kc", 25, "-hc_effects", "gravity,wind",
            "-hc_wind_velocity", "4,1,0", "-hc_wind_gust_amplitude", 0.8, "-hc_wind_gust_frequency", 5,
            "-hc_integrator", "rk4", "-hc_output_every", 100000]

    def final(dt):
        steps = int(round(0.2 / dt))
        f, _ = run(tmp_path, f"rk4_{steps}", args + ["-hc_dt", dt, "-hc_steps", steps])
        with f:
            return f[f"steps/{steps:06d}/position"][()]

    reference = final(2.5e-5)
    errors = [np.abs(final(dt) - reference).max() for dt in (1e-3, 5e-4, 2.5e-4)]
    slopes = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(3.6 < s < 4.4 for s in slopes), (errors, slopes)
