"""Distribution: results, counts and the criterion's verdicts do not depend on the number of ranks
or on the partitioner; bad rank counts fail clearly."""
import h5py
import numpy as np
import pytest

from conftest import run_hycloth

CLOTH = ["-hc_nx", "14", "-hc_ny", "12", "-hc_steps", "50", "-hc_output_every", "50", "-ksp_rtol", "1e-12"]


def run(tmp_path, name, args, ranks):
    return h5py.File(run_hycloth(args, ranks, tmp_path, output=tmp_path / f"{name}.h5").output, "r")


@pytest.mark.parametrize("integrator", ["hybrid", "implicit", "hybrid_bdf2"])
def test_positions_agree_across_ranks_and_partitioners(tmp_path, integrator):
    ref = run(tmp_path, "ref", CLOTH + ["-hc_integrator", integrator], 1)
    x_ref = ref["steps/000050/position"][:]
    stats_ref = ref["stats"][:]
    for ranks in (2, 3, 4):
        for partition in ("metis", "contiguous", "metis_recursive", "ptscotch", "grid"):
            f = run(tmp_path, f"{partition}{ranks}", CLOTH + ["-hc_integrator", integrator, "-hc_partition", partition], ranks)
            assert f.attrs["partition"].decode() == partition and f.attrs["ranks"] == ranks
            diff = np.max(np.abs(f["steps/000050/position"][:] - x_ref))
            assert diff < 1e-9, f"{partition} on {ranks} ranks differs by {diff:.2e}"
            s = f["stats"][:]
            # the same verdicts of the criterion, and so the same subregions, on any layout
            np.testing.assert_array_equal(s["implicit_particles"], stats_ref["implicit_particles"])
            np.testing.assert_array_equal(s["subregions"], stats_ref["subregions"])
            np.testing.assert_array_equal(s["largest_subregion"], stats_ref["largest_subregion"])
            # energies agree to round-off
            np.testing.assert_allclose(s["kinetic_energy"] + s["potential_energy"],
                                       stats_ref["kinetic_energy"] + stats_ref["potential_energy"], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("ranks", [1, 2, 3, 4])
def test_counts_mass_and_energy_do_not_depend_on_ranks(tmp_path, ranks):
    f = run(tmp_path, "c", ["-hc_nx", "20", "-hc_ny", "9", "-hc_steps", "1"], ranks)
    assert f.attrs["particles"] == 180
    assert (f.attrs["springs_structural"], f.attrs["springs_shear"], f.attrs["springs_bending"]) == (19 * 9 + 20 * 8, 2 * 19 * 8, 18 * 9 + 20 * 7)
    assert f["mesh/mass"][:].sum() == pytest.approx(0.2, rel=1e-12)  # 1 m^2 at 0.2 kg/m^2
    ref = run(tmp_path, "r", ["-hc_nx", "20", "-hc_ny", "9", "-hc_steps", "1"], 1)
    assert f.attrs["initial_potential_energy"] == pytest.approx(ref.attrs["initial_potential_energy"], rel=1e-13)
    assert f["stats"]["potential_energy"][0] == pytest.approx(ref["stats"]["potential_energy"][0], rel=1e-12)


def test_metis_cuts_fewer_springs_than_contiguous(tmp_path):
    metis = run(tmp_path, "m", ["-hc_steps", "1", "-hc_partition", "metis"], 4)
    contiguous = run(tmp_path, "c", ["-hc_steps", "1", "-hc_partition", "contiguous"], 4)
    assert 0 < metis.attrs["edge_cut"] < contiguous.attrs["edge_cut"]
    assert 1.0 <= metis.attrs["load_imbalance"] < 1.05
    assert contiguous.attrs["load_imbalance"] == 1.0


def test_more_ranks_than_particles_is_a_clear_error(tmp_path):
    proc = run_hycloth(["-hc_nx", "2", "-hc_ny", "2", "-hc_output", tmp_path / "x.h5"], ranks=5, cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert "4 particles cannot be shared by 5 ranks" in proc.stdout + proc.stderr
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.parametrize("ranks", [1, 2, 3])
def test_local_subregion_solve_agrees_with_global(tmp_path, ranks):
    # a heavy cloth at a small step: a few implicit subregions along the border, some inside one rank
    args = CLOTH + ["-hc_density", "2", "-hc_dt", "1.5e-3", "-hc_nx", "24", "-hc_ny", "24"]
    ref = run(tmp_path, "global", args + ["-hc_subregion_solve", "global"], 1)
    f = run(tmp_path, "local", args + ["-hc_subregion_solve", "local"], ranks)
    s = f["stats"][:]
    assert s["subregions"].max() > 1 and s["implicit_particles"].max() < 24 * 24 / 2
    assert np.max(np.abs(f["steps/000050/position"][:] - ref["steps/000050/position"][:])) < 1e-9
    assert np.all(s["ksp_reason"] > 0) and np.all(s["ksp_residual"] < 1e-10)


@pytest.mark.parametrize("ranks", [2, 3])
def test_reverse_scatter_forces_agree_with_redundant(tmp_path, ranks):
    args = CLOTH + ["-hc_integrator", "explicit", "-hc_dt", "2e-4"]
    redundant = run(tmp_path, "redundant", args + ["-hc_ghost_forces", "redundant"], ranks)
    reverse = run(tmp_path, "reverse", args + ["-hc_ghost_forces", "reverse"], ranks)
    # the same sums in another order: round-off only
    assert np.max(np.abs(reverse["steps/000050/position"][:] - redundant["steps/000050/position"][:])) < 1e-12
