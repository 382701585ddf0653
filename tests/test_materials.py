"""Materials per region of the grid: masses, stiffness, and the criterion that follows them."""
import h5py
import numpy as np
import pytest

from conftest import run_hycloth, petsc_error_message

HEM = ["-hc_nx", "12", "-hc_ny", "10", "-hc_regions", "1", "-hc_region1_rect", "0,11,8,9",
       "-hc_region1_mass_scale", "3", "-hc_region1_ks", "5e5", "-hc_region1_kc", "5e5"]


def run(tmp_path, name, args, ranks=1):
    return h5py.File(run_hycloth(args, ranks, tmp_path, output=tmp_path / f"{name}.h5").output, "r")


def test_region_masses_and_labels(tmp_path):
    plain = run(tmp_path, "plain", HEM[:4] + ["-hc_steps", "1"])
    hem = run(tmp_path, "hem", HEM + ["-hc_steps", "1"])
    region = hem["mesh/region"][:]
    rows = np.arange(120) // 12
    np.testing.assert_array_equal(region, np.where(rows >= 8, 1, 0))
    np.testing.assert_allclose(hem["mesh/mass"][:], plain["mesh/mass"][:] * np.where(region == 1, 3, 1), rtol=1e-14)


@pytest.mark.parametrize("ranks", [1, 2])
def test_a_stiff_region_goes_implicit_and_the_rest_stays_explicit(tmp_path, ranks):
    # a small step at which the cloth's own springs pass the criterion and the hem's do not
    f = run(tmp_path, "hem", HEM + ["-hc_dt", "2e-4", "-hc_steps", "50", "-hc_output_every", "10", "-hc_kc", "25"], ranks)
    region = f["mesh/region"][:]
    rows = np.arange(120) // 12
    for k in list(f["steps"])[1:]:
        implicit = f["steps"][k]["implicit"][:]
        assert implicit[region == 1].all()  # the stiff hem
        assert not implicit[rows <= 6].any()  # two rows away from it: explicit
    assert f["stats"]["subregions"].max() >= 1


def test_regions_give_the_same_results_on_any_rank_count(tmp_path):
    args = HEM + ["-hc_dt", "2e-4", "-hc_steps", "40", "-hc_output_every", "40", "-ksp_type", "cg", "-pc_type", "jacobi", "-ksp_rtol", "1e-10"]
    one, two = run(tmp_path, "one", args, 1), run(tmp_path, "two", args, 2)
    assert np.max(np.abs(one["steps/000040/position"][:] - two["steps/000040/position"][:])) < 1e-9


@pytest.mark.parametrize("args, option", [
    (["-hc_regions", "5"], "-hc_regions"),
    (["-hc_regions", "1"], "-hc_region1_rect"),
    (["-hc_regions", "1", "-hc_region1_rect", "0,12,0,0"], "-hc_region1_rect"),
    (["-hc_regions", "1", "-hc_region1_rect", "3,2,0,0"], "-hc_region1_rect"),
    (["-hc_regions", "1", "-hc_region1_rect", "0,1,0,1", "-hc_region1_ks", "-5"], "-hc_region1_ks"),
    (["-hc_regions", "1", "-hc_region1_rect", "0,1,0,1", "-hc_region1_mass_scale", "0"], "-hc_region1_mass_scale"),
])
def test_bad_region_options_are_named(tmp_path, args, option):
    proc = run_hycloth(["-hc_nx", "12", "-hc_ny", "10", "-hc_output", tmp_path / "x.h5"] + args, cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert any(option in line for line in petsc_error_message(proc.stdout + proc.stderr)), proc.stdout + proc.stderr
    assert not (tmp_path / "x.h5").exists()


def grouped_obj(path, n=5):
    """An n x n quad grid whose last row of faces is in group `hem`, the rest in `body`."""
    lines = [f"v {i / (n - 1)} 0 {-j / (n - 1)}" for j in range(n) for i in range(n)]
    for j in range(n - 1):
        lines.append("g hem" if j == n - 2 else "g body")
        for i in range(n - 1):
            a = j * n + i + 1
            lines.append(f"f {a} {a + 1} {a + n + 1} {a + n}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("ranks", [1, 2])
def test_regions_from_mesh_groups(tmp_path, ranks):
    mesh = grouped_obj(tmp_path / "flag.obj")
    plain = run(tmp_path, "plain", ["-hc_mesh", mesh, "-hc_steps", "1"], ranks)
    f = run(tmp_path, "groups", ["-hc_mesh", mesh, "-hc_steps", "1", "-hc_regions", "1", "-hc_region1_group", "hem",
                                 "-hc_region1_mass_scale", "2"], ranks)
    region = f["mesh/region"][:]
    rows = np.arange(25) // 5
    np.testing.assert_array_equal(region, np.where(rows >= 3, 1, 0))  # the corners of the last row of faces
    np.testing.assert_allclose(f["mesh/mass"][:], plain["mesh/mass"][:] * np.where(region == 1, 2, 1), rtol=1e-14)


def test_a_group_the_mesh_lacks_is_named(tmp_path):
    mesh = grouped_obj(tmp_path / "flag.obj")
    proc = run_hycloth(["-hc_mesh", mesh, "-hc_regions", "1", "-hc_region1_group", "sleeve", "-hc_output", tmp_path / "x.h5"],
                       cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert any("-hc_region1_group sleeve" in line and "no such group" in line for line in petsc_error_message(proc.stdout + proc.stderr))
    assert not (tmp_path / "x.h5").exists()
