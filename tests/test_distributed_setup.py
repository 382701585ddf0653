"""The distributed set-up (issue 15): no rank holds the whole cloth, the mesh each rank builds of its
block adds up to the one mesh the output shows at any rank count, and the partitioners (metis,
ptscotch, grid, contiguous) share the particles as they say."""
import re

import h5py
import numpy as np
import pytest

from conftest import REPO, petsc_error_message, run_hycloth
from test_materials import grouped_obj

# a grid with a region and pins on two edges, so that every per-particle field of /mesh varies
GRID = ["-hc_nx", "13", "-hc_ny", "9", "-hc_steps", "4", "-hc_output_every", "4", "-hc_regions", "1",
        "-hc_region1_rect", "2,7,5,8", "-hc_region1_mass_scale", "2", "-hc_pins", "top,left"]


def run(tmp_path, name, args, ranks):
    return h5py.File(run_hycloth(args, ranks, tmp_path, output=tmp_path / f"{name}.h5").output, "r")


def mesh_of(f):
    return {name: (f["mesh"][name][()], f["mesh"][name].attrs["crc32"]) for name in f["mesh"]}


def assert_same_mesh(f, ref, what):
    got, want = mesh_of(f), mesh_of(ref)
    assert got.keys() == want.keys(), what
    for name, (data, crc) in want.items():
        np.testing.assert_array_equal(got[name][0], data, err_msg=f"/mesh/{name}, {what}")
        assert got[name][1] == crc, f"/mesh/{name} checksum, {what}"


@pytest.mark.parametrize("partition", ["metis", "ptscotch", "grid"])
def test_grid_mesh_is_the_same_at_any_rank_count(tmp_path, partition):
    ref = run(tmp_path, "ref", GRID, 1)
    assert ref["mesh/pinned"].shape[0] == 13 + 8 and ref["mesh/region"][()].max() == 1
    x_ref = ref["steps/000004/position"][()]
    for ranks in (2, 3, 4):
        f = run(tmp_path, f"{partition}{ranks}", GRID + ["-hc_partition", partition], ranks)
        assert_same_mesh(f, ref, f"{partition} on {ranks} ranks")
        np.testing.assert_allclose(f["steps/000004/position"][()], x_ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("ranks", [2, 3])
def test_mesh_file_is_the_same_at_any_rank_count(tmp_path, ranks):
    mesh = grouped_obj(tmp_path / "flag.obj", n=7)
    args = ["-hc_mesh", mesh, "-hc_steps", "2", "-hc_regions", "1", "-hc_region1_group", "hem", "-hc_region1_ks", "80",
            "-hc_pin_indices", "0,6"]
    ref = run(tmp_path, "ref", args, 1)
    f = run(tmp_path, f"r{ranks}", args, ranks)
    assert_same_mesh(f, ref, f"{ranks} ranks")
    np.testing.assert_allclose(f["steps/000002/position"][()], ref["steps/000002/position"][()], rtol=0, atol=1e-12)


def malloc_peaks(result):
    """-memory_view with -malloc_debug: the largest and smallest rank's peak of PetscMalloc'd bytes."""
    line = next(l for l in result.stdout.splitlines() if l.startswith("Maximum (over computational time) space PetscMalloc()ed"))
    peak_max, peak_min = re.search(r"max (\S+) min (\S+)", line).groups()
    return float(peak_max), float(peak_min)


def assert_peaks_fall_with_the_ranks(tmp_path, args):
    """At 2 and 3 ranks the largest rank's PetscMalloc peak is at most 1/ranks of one rank's, plus 6%,
    and within 10% of the smallest rank's"""
    one, _ = malloc_peaks(run_hycloth(args, 1, tmp_path))
    for ranks in (2, 3):
        most, least = malloc_peaks(run_hycloth(args, ranks, tmp_path))
        assert most < (1 / ranks + 0.06) * one, f"{ranks} ranks: a rank allocated {most / one:.2f} of one rank's peak"
        assert most < 1.1 * least, f"{ranks} ranks: peaks {most:.3g} and {least:.3g} bytes"


def test_no_rank_allocates_the_whole_cloth(tmp_path):
    # an explicit run keeps no matrix: the mesh and the state are what a rank allocates; before the
    # distributed set-up every rank built the whole mesh (3 ranks: 0.55 of one rank's peak each)
    args = ["-hc_nx", "300", "-hc_ny", "300", "-hc_integrator", "explicit", "-hc_dt", "1e-5", "-hc_steps", "1",
            "-hc_output", "none", "-malloc_debug", "-memory_view"]
    assert_peaks_fall_with_the_ranks(tmp_path, args)


def quad_grid_obj(path, n):
    """An n x n grid of quads as a mesh file: vertices row by row, then the faces"""
    lines = [f"v {i * 0.01:.4f} 0 {-j * 0.01:.4f}" for j in range(n) for i in range(n)]
    lines += [f"f {j * n + i + 1} {j * n + i + 2} {(j + 1) * n + i + 2} {(j + 1) * n + i + 1}" for j in range(n - 1) for i in range(n - 1)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_no_rank_reads_the_whole_mesh_file(tmp_path):
    # every rank reads its chunk of the file and keeps its block of the mesh (src/model/obj_read.c);
    # before, every rank read the whole file and built the whole mesh before cutting it to its block
    mesh = quad_grid_obj(tmp_path / "grid.obj", 300)
    args = ["-hc_mesh", mesh, "-hc_integrator", "explicit", "-hc_dt", "1e-5", "-hc_steps", "1", "-hc_output", "none",
            "-malloc_debug", "-memory_view"]
    assert_peaks_fall_with_the_ranks(tmp_path, args)


def owners(f, step):
    return f[f"steps/{step}/rank"][()]


def test_grid_partition_is_rectangles(tmp_path):
    nx, ny = 12, 10
    # px x py = ranks with the shortest cut (px - 1) ny + (py - 1) nx
    for ranks, (px, py) in ((2, (2, 1)), (3, (3, 1)), (4, (2, 2))):
        f = run(tmp_path, f"g{ranks}", ["-hc_nx", nx, "-hc_ny", ny, "-hc_steps", "1", "-hc_partition", "grid"], ranks)
        rank = owners(f, "000000").reshape(ny, nx)
        for r in range(ranks):
            rows, cols = np.nonzero(rank == r)
            box = (rows.max() - rows.min() + 1) * (cols.max() - cols.min() + 1)
            assert box == rows.size, f"rank {r} of {ranks} owns no rectangle"
            assert rows.max() - rows.min() + 1 in (ny // py, -(-ny // py)) and cols.max() - cols.min() + 1 in (nx // px, -(-nx // px))
        assert all(len(set(rank[j])) == px for j in range(ny)) and all(len(set(rank[:, i])) == py for i in range(nx))


def test_partitioners_cut_fewer_springs_than_contiguous(tmp_path):
    cuts = {p: run(tmp_path, p, ["-hc_nx", 16, "-hc_ny", 16, "-hc_steps", "1", "-hc_partition", p], 4).attrs["edge_cut"]
            for p in ("contiguous", "metis", "ptscotch", "grid")}
    for p in ("metis", "ptscotch", "grid"):
        assert 0 < cuts[p] < cuts["contiguous"], cuts


def test_grid_partition_needs_the_grid(tmp_path):
    proc = run_hycloth(["-hc_mesh", REPO / "meshes" / "disk.obj", "-hc_partition", "grid", "-hc_output", tmp_path / "x.h5"], 2,
                       tmp_path, check=False)
    assert proc.returncode != 0 and not (tmp_path / "x.h5").exists()
    assert any("-hc_partition grid needs the grid" in line for line in petsc_error_message(proc.stdout + proc.stderr))


FLAG_HEM = ["-options_file_yaml", REPO / "meshes" / "flag_hem.yaml", "-hc_steps", "200", "-hc_output_every", "200", "-ksp_rtol", "1e-12"]


@pytest.mark.parametrize("ranks", [2, 3])
def test_weighted_partition_balances_the_implicit_rows(tmp_path, ranks):
    # flag_hem's stiff hem is its one implicit subregion: by particles alone, one rank holds most of it
    ref = run(tmp_path, "ref", FLAG_HEM, 1)
    plain = run(tmp_path, "plain", FLAG_HEM + ["-hc_partition_weights", "none"], ranks)
    weighed = run(tmp_path, "weighed", FLAG_HEM, ranks)
    rows = lambda f: f["stats"]["implicit_rows_max"] / np.maximum(1, f["stats"]["implicit_rows_min"])
    assert rows(plain).max() > 1.3 and plain.attrs["partition_weighted"] == 0
    assert weighed.attrs["partition_weighted"] == 1 and weighed.attrs["implicit_imbalance_initial"] > 1.1
    assert weighed.attrs["implicit_imbalance"] < 1.1 and rows(weighed).max() <= 1.2, rows(weighed).max()
    # every particle and spring is still there, and the trajectory is the same to solver tolerance
    assert_same_mesh(weighed, ref, f"weighted on {ranks} ranks")
    np.testing.assert_array_equal(weighed["stats"]["implicit_particles"], ref["stats"]["implicit_particles"])
    np.testing.assert_allclose(weighed["steps/000200/position"][()], ref["steps/000200/position"][()], rtol=0, atol=1e-8)


def test_balanced_split_keeps_the_first_partition(tmp_path):
    # the implicit integrator makes every free particle implicit: nothing to weigh, the run is the same bits
    args = ["-hc_nx", "12", "-hc_ny", "10", "-hc_steps", "10", "-hc_integrator", "implicit"]
    weighed, plain = run(tmp_path, "w", args, 2), run(tmp_path, "p", args + ["-hc_partition_weights", "none"], 2)
    assert weighed.attrs["partition_weighted"] == 0 and 0 < weighed.attrs["implicit_imbalance_initial"] <= 1.1
    np.testing.assert_array_equal(weighed["steps/000010/position"][()], plain["steps/000010/position"][()])


@pytest.mark.parametrize("ranks", [2, 3])
def test_rebalance_keeps_every_particle_spring_and_ghost(tmp_path, ranks):
    # the partition by particles alone, then -hc_rebalance: the check at step 10 finds the hem on one rank
    ref = run(tmp_path, "ref", FLAG_HEM, 1)
    f = run(tmp_path, "rebalanced", FLAG_HEM + ["-hc_partition_weights", "none", "-hc_rebalance", "10"], ranks)
    s, r = f["stats"][()], ref["stats"][()]
    assert list(s["step"][s["rebalance_seconds"] > 0]) == [10]
    rows = s["implicit_rows_max"] / np.maximum(1, s["implicit_rows_min"])
    assert rows[:10].min() > 1.3 and rows[10:].max() <= 1.2, rows
    # the same particles implicit, the same energies (every spring still counted once), the same trajectory
    np.testing.assert_array_equal(s["implicit_particles"], r["implicit_particles"])
    np.testing.assert_array_equal(s["subregions"], r["subregions"])
    np.testing.assert_allclose(s["potential_energy"], r["potential_energy"], rtol=1e-9)
    np.testing.assert_allclose(s["kinetic_energy"], r["kinetic_energy"], rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(f["steps/000200/position"][()], ref["steps/000200/position"][()], rtol=0, atol=1e-8)
    assert_same_mesh(f, ref, f"rebalanced on {ranks} ranks")


@pytest.mark.parametrize("scene, integrator", [("sphere_drape", "hybrid"), ("tablecloth", "hybrid"), ("tablecloth", "hybrid_bdf2")])
def test_rebalance_every_step_agrees_with_none(tmp_path, scene, integrator):
    # a repartition after every step (any imbalance): the solver, contacts, colliders and wind start
    # over each time; bdf2's previous state moves to the new partition
    args = ["-options_file_yaml", REPO / "meshes" / f"{scene}.yaml", "-hc_steps", "12", "-hc_output_every", "12", "-ksp_rtol", "1e-10", "-hc_solver", "ksp",
            "-hc_integrator", integrator]
    plain = run(tmp_path, "plain", args, 2)
    f = run(tmp_path, "every", args + ["-hc_rebalance", "1", "-hc_rebalance_threshold", "1.000001"], 2)
    s = f["stats"][()]
    assert (s["rebalance_seconds"] > 0).sum() >= 6
    np.testing.assert_allclose(f["steps/000012/position"][()], plain["steps/000012/position"][()], rtol=0, atol=1e-7)


def test_subregions_per_rank_add_up(tmp_path):
    # at 2 ranks a subregion has particles on one rank or, crossing, on both: the two ranks' counts
    # add up to the subregions plus the crossing ones; at 1 rank the one rank has them all
    args = ["-options_file_yaml", REPO / "meshes" / "hanging.yaml", "-hc_integrator", "hybrid", "-hc_steps", "40", "-hc_output_every", "40"]
    one, two = run(tmp_path, "one", args, 1)["stats"][()], run(tmp_path, "two", args, 2)["stats"][()]
    assert one["subregions"].max() > 1
    np.testing.assert_array_equal(one["subregions_rank_min"], one["subregions"])
    np.testing.assert_array_equal(one["subregions_rank_max"], one["subregions"])
    assert two["crossing_subregions"].max() > 0, "the scene should have a subregion across the ranks"
    np.testing.assert_array_equal(two["subregions_rank_min"] + two["subregions_rank_max"], two["subregions"] + two["crossing_subregions"])
