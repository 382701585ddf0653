"""Contact inside the implicit solve (-hc_contact solve, src/contact/constraints.c): a particle the step would
take into a collider lands on it in that step, the constraints reach the other rank's ghosts, and
-hc_contact project keeps the projection after the step. The energy this saves at large steps is
asserted by the stability suite (impact_sphere_h30, impact_box_h30)."""
import h5py
import numpy as np
import pytest

from conftest import run_hycloth, petsc_error_message

PLANE_Z, THICKNESS = -0.02, 0.005
DROP = ["-hc_nx", 6, "-hc_ny", 6, "-hc_dt", 1 / 30, "-hc_steps", 4, "-hc_output_every", 1, "-hc_effects", "gravity,plane",
        "-hc_pins", "none", "-hc_orientation", "horizontal", "-hc_plane_point", f"0,0,{PLANE_Z}", "-hc_plane_friction", 1]
# the drop's step 2 goes 0.7 cm below the plane's thickness, 3.5% of the spacing (0.2 m): below the
# default -hc_contact_depth 0.1, so it takes -hc_contact_depth 0 to have it in the solve
ALWAYS = ["-hc_contact_depth", 0]


def run(tmp_path, args, ranks=1, name="run"):
    f = h5py.File(run_hycloth(args, ranks, tmp_path, output=tmp_path / f"{name}.h5").output, "r")
    return f, [f["steps"][k]["position"][()] for k in sorted(f["steps"])], [f["steps"][k]["velocity"][()] for k in sorted(f["steps"])]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["implicit", "hybrid"])
def test_a_falling_cloth_lands_on_the_plane_in_the_step_it_would_pass_it(tmp_path, integrator, ranks):
    """Dropped flat from 1.5 cm above the plane's thickness at h = 1/30 s: step 1 falls 1.1 cm,
    step 2 would fall 2.2 cm more, through the plane. In step 2 every particle is constrained
    (stats `contacts`), lands exactly on the plane plus its thickness, and stops there (friction 1
    holds it: sticking); it stays at rest."""
    f, x, v = run(tmp_path, DROP + ALWAYS + ["-hc_integrator", integrator], ranks)
    contacts = f["stats"]["contacts"]
    assert contacts[0] == 0 and np.all(contacts[1:] == 36), contacts
    assert np.all(x[1][:, 2] > PLANE_Z + THICKNESS + 1e-3)
    for k in (2, 3, 4):
        np.testing.assert_allclose(x[k][:, 2], PLANE_Z + THICKNESS, rtol=0, atol=1e-12)
        np.testing.assert_allclose(x[k][:, :2], x[0][:, :2], rtol=0, atol=1e-12)
        assert np.abs(v[k]).max() < 1e-12


def test_project_keeps_the_projection_after_the_step(tmp_path):
    """-hc_contact project: no particle is constrained in the solve; the projection puts them on the
    plane all the same."""
    f, x, v = run(tmp_path, DROP + ["-hc_integrator", "implicit", "-hc_contact", "project"])
    assert np.all(f["stats"]["contacts"] == 0)
    np.testing.assert_allclose(x[-1][:, 2], PLANE_Z + THICKNESS, rtol=0, atol=1e-12)


def test_a_shallow_contact_is_left_to_the_projection(tmp_path):
    """At the default -hc_contact_depth 0.1 the drop's 0.7 cm (3.5% of the spacing) costs no second
    solve: nothing is constrained, and the projection puts the cloth on the plane all the same; at
    0.03 the same step is solved with its contacts."""
    f, x, _ = run(tmp_path, DROP + ["-hc_integrator", "implicit"], name="shallow")
    assert np.all(f["stats"]["contacts"] == 0)
    np.testing.assert_allclose(x[2][:, 2], PLANE_Z + THICKNESS, rtol=0, atol=1e-12)
    f, _, _ = run(tmp_path, DROP + ["-hc_integrator", "implicit", "-hc_contact_depth", 0.03], name="deep")
    assert f["stats"]["contacts"][1] == 36


def test_contacts_across_ranks_agree_with_one_rank(tmp_path):
    """A 10x10 cloth dropped onto a ball at h = 1/30 s, solved tightly: the constraints of particles
    whose neighbours live on the other rank reach them as ghosts, so 2 ranks give 1 rank's
    trajectory."""
    args = ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", 1 / 30, "-hc_steps", 12, "-hc_output_every", 12, "-hc_effects", "gravity,sphere,plane",
            "-hc_pins", "none", "-hc_orientation", "horizontal", "-hc_origin", "0,-0.5,0", "-hc_sphere_center", "0.5,0,-0.5",
            "-hc_sphere_radius", 0.25, "-hc_plane_point", "0,0,-1", "-hc_integrator", "implicit", "-ksp_rtol", 1e-13]
    one, x1, _ = run(tmp_path, args, 1, "one")
    two, x2, _ = run(tmp_path, args, 2, "two")
    assert one["stats"]["contacts"].max() > 10
    np.testing.assert_array_equal(one["stats"]["contacts"], two["stats"]["contacts"])
    np.testing.assert_allclose(x2[-1], x1[-1], rtol=0, atol=1e-9)


def test_a_bad_contact_mode_is_named(tmp_path):
    out = tmp_path / "run.h5"
    proc = run_hycloth(DROP + ["-hc_contact", "glue", "-hc_output", out], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert "-hc_contact" in " ".join(petsc_error_message(proc.stdout + proc.stderr))
    assert not out.exists()
