"""The HDF5 file and its XDMF companion: layout, values, what VTK's XDMF reader (ParaView's) sees,
and that a run killed part way leaves a readable file marked incomplete."""
import os
import subprocess
import time

import h5py
import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

from hycloth import runs

from conftest import h5_str, kill_run, run_hycloth, session_process_groups

NX, NY, STEPS, EVERY, DT = 6, 5, 10, 4, 1e-3
FRAMES = [0, 4, 8, 10]  # step 0, every EVERY steps, and the last step
RUN = ["-hc_nx", NX, "-hc_ny", NY, "-hc_steps", STEPS, "-hc_output_every", EVERY, "-hc_dt", DT]


def spring_counts(nx, ny):
    return {"structural": (nx - 1) * ny + nx * (ny - 1),
            "shear": 2 * (nx - 1) * (ny - 1),
            "bending": (nx - 2) * ny + nx * (ny - 2)}


def grid_positions(nx, ny, width=1.0, height=1.0):
    """Particle (i, j) at input index j*nx + i; row 0 on top; the cloth hangs in the x-z plane."""
    j, i = np.divmod(np.arange(nx * ny), nx)
    return np.column_stack([i * width / (nx - 1), np.zeros(nx * ny), -j * height / (ny - 1)])


@pytest.fixture(params=[1, 2], ids=["1rank", "2ranks"])
def small_run(request, tmp_path):
    """One 6x5, 10-step run with output every 4 steps: (ranks, path of the .h5 file)."""
    out = tmp_path / "cloth.h5"
    run_hycloth(RUN + ["-hc_output", out], ranks=request.param, cwd=tmp_path)
    return request.param, out


def test_root_attributes(small_run):
    ranks, out = small_run
    counts = spring_counts(NX, NY)
    with h5py.File(out, "r") as f:
        a = f.attrs
        assert a["complete"] == 1
        assert a["particles"] == NX * NY
        assert a["springs_structural"] == counts["structural"]
        assert a["springs_shear"] == counts["shear"]
        assert a["springs_bending"] == counts["bending"]
        assert h5_str(a["integrator"]) == "hybrid"  # the default
        assert a["dt"] == pytest.approx(DT)
        assert a["hybrid_threshold"] == pytest.approx(0.2)  # the default
        assert a["steps"] == STEPS
        assert a["output_every"] == EVERY
        assert a["ranks"] == ranks
        options = h5_str(a["options"])
        for opt in ("-hc_nx 6", "-hc_ny 5", "-hc_steps 10", "-hc_output_every 4"):
            assert opt in options, options
        assert h5_str(a["format"]).strip() != ""


def test_mesh_datasets(small_run):
    _, out = small_run
    npart = NX * NY
    counts = spring_counts(NX, NY)
    with h5py.File(out, "r") as f:
        rest = f["mesh/rest_position"][()]
        assert rest.shape == (npart, 3)
        np.testing.assert_allclose(rest, grid_positions(NX, NY), atol=1e-14)
        mass = f["mesh/mass"][()]
        assert mass.shape == (npart,) and np.all(mass > 0)
        # default density 0.2 over a 1 m x 1 m cloth: the masses add up to 0.2 kg
        assert mass.sum() == pytest.approx(0.2)
        springs, family = f["mesh/springs"][()], f["mesh/spring_family"][()]
        assert springs.shape == (sum(counts.values()), 2)
        assert family.shape == (springs.shape[0],)
        assert np.issubdtype(springs.dtype, np.integer)
        per_family = list(np.bincount(family, minlength=3))
        assert per_family == [counts["structural"], counts["shear"], counts["bending"]]
        assert springs.min() >= 0 and springs.max() < npart
        assert np.all(springs[:, 0] != springs[:, 1])
        quads = f["mesh/quads"][()]
        assert quads.shape == ((NX - 1) * (NY - 1), 4)
        assert quads.min() >= 0 and quads.max() < npart
        # default pins top_left,top_right: the two ends of row 0
        assert list(f["mesh/pinned"][()]) == [0, NX - 1]


def test_spring_pairs_match_families(small_run):
    """Each family joins the particle pairs its definition says: structural neighbours, quad
    diagonals, skip-one neighbours."""
    _, out = small_run
    with h5py.File(out, "r") as f:
        springs, family = f["mesh/springs"][()], f["mesh/spring_family"][()]
    j, i = np.divmod(springs, NX)
    di, dj = np.abs(i[:, 1] - i[:, 0]), np.abs(j[:, 1] - j[:, 0])
    expected = {0: [(0, 1), (1, 0)], 1: [(1, 1)], 2: [(0, 2), (2, 0)]}
    for fam, shapes in expected.items():
        got = {(int(a), int(b)) for a, b in zip(di[family == fam], dj[family == fam])}
        assert got == set(shapes), f"family {fam} joins pairs {got}"
    # no pair twice
    pairs = {tuple(sorted(p)) for p in springs.tolist()}
    assert len(pairs) == len(springs)


def test_step_frames(small_run):
    _, out = small_run
    with h5py.File(out, "r") as f:
        assert sorted(f["steps"].keys()) == [f"{s:06d}" for s in FRAMES]
        for s in FRAMES:
            g = f[f"steps/{s:06d}"]
            assert g.attrs["step"] == s
            assert g.attrs["time"] == pytest.approx(s * DT, rel=1e-12, abs=1e-15)
            assert g["position"].shape == (NX * NY, 3)
            assert g["velocity"].shape == (NX * NY, 3)
            assert np.all(np.isfinite(g["position"][()])) and np.all(np.isfinite(g["velocity"][()]))
        # the initial state is the rest shape (default -hc_initial_stretch 1), at rest
        rest = f["mesh/rest_position"][()]
        np.testing.assert_array_equal(f["steps/000000/position"][()], rest)
        np.testing.assert_allclose(f["steps/000000/position"][()], grid_positions(NX, NY), atol=1e-14)
        np.testing.assert_array_equal(f["steps/000000/velocity"][()], 0)
        # by the last step gravity has moved the free particles but not the pinned ones
        last = f[f"steps/{STEPS:06d}/position"][()]
        pinned = f["mesh/pinned"][()]
        np.testing.assert_array_equal(last[pinned], rest[pinned])
        free = np.setdiff1d(np.arange(NX * NY), pinned)
        assert np.all(last[free, 2] < rest[free, 2])


def test_stats_table(small_run):
    _, out = small_run
    fields = ["step", "time", "kinetic_energy", "potential_energy", "implicit_particles", "subregions", "largest_subregion", "crossing_subregions",
              "ksp_iterations", "ksp_residual", "ksp_reason", "newton_iterations", "newton_residual", "contacts", "ksp_fallbacks", "wall_seconds",
              "solver", "solver_estimate", "implicit_rows_min", "implicit_rows_max", "rebalance_seconds",
              "subregions_rank_min", "subregions_rank_max", "stiff_subregions", "external_work",
              "substeps", "rejected_substeps", "integrator_fallbacks", "dt_min", "dt_max", "error_estimate",
              "self_contacts", "self_impacts", "self_frozen"]
    with h5py.File(out, "r") as f:
        stats = f["stats"][()]
    assert list(stats.dtype.names) == fields
    assert len(stats) == STEPS
    assert list(stats["step"]) == list(range(1, STEPS + 1))
    np.testing.assert_allclose(stats["time"], np.arange(1, STEPS + 1) * DT, rtol=1e-12)
    assert np.all(np.diff(stats["time"]) > 0)
    assert np.all(stats["kinetic_energy"] > 0)  # falling from rest
    assert np.all(stats["wall_seconds"] >= 0)
    # fixed steps: one substep of -hc_dt each, nothing estimated
    assert (stats["substeps"] == 1).all() and (stats["rejected_substeps"] == 0).all()
    assert (stats["dt_min"] == DT).all() and (stats["dt_max"] == DT).all() and (stats["error_estimate"] == 0).all()


def xdmf_reader(xmf):
    reader = vtkXdmfReader()
    reader.SetFileName(str(xmf))
    reader.UpdateInformation()
    return reader


def frame(reader, time_value=None):
    """The unstructured grid the reader gives (for one time, if given)."""
    if time_value is None:
        reader.Update()
    else:
        reader.UpdateTimeStep(time_value)
    out = reader.GetOutputDataObject(0)
    if out.IsA("vtkMultiBlockDataSet"):  # a collection may come as blocks: take the one grid
        assert out.GetNumberOfBlocks() == 1
        out = out.GetBlock(0)
    assert out.IsA("vtkUnstructuredGrid"), out.GetClassName()
    return out


def test_xdmf_opens_in_vtk(small_run):
    _, out = small_run
    xmf = out.with_suffix(".xmf")
    assert xmf.exists()
    assert not xmf.with_name(xmf.name + ".tmp").exists()  # written whole, then renamed
    reader = xdmf_reader(xmf)
    key = vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    info = reader.GetOutputInformation(0)
    assert info.Has(key)
    times = [info.Get(key, k) for k in range(info.Length(key))]
    np.testing.assert_allclose(times, np.array(FRAMES) * DT, rtol=1e-12, atol=1e-15)

    with h5py.File(out, "r") as f:
        first = f["steps/000000/position"][()]
        last = f[f"steps/{STEPS:06d}/position"][()]
        velocity_last = f[f"steps/{STEPS:06d}/velocity"][()]
        quads = f["mesh/quads"][()]

    grid = frame(reader)
    assert grid.GetNumberOfPoints() == NX * NY
    assert grid.GetNumberOfCells() == (NX - 1) * (NY - 1)
    assert all(grid.GetCellType(c) == 9 for c in range(grid.GetNumberOfCells()))  # VTK_QUAD
    cell = grid.GetCell(0)
    assert [cell.GetPointId(k) for k in range(4)] == list(quads[0])
    velocity = grid.GetPointData().GetArray("velocity")
    assert velocity is not None and velocity.GetNumberOfComponents() == 3
    assert velocity.GetNumberOfTuples() == NX * NY
    np.testing.assert_allclose(vtk_to_numpy(grid.GetPoints().GetData()), first, rtol=0, atol=0)

    # the last time gives the last frame, not the first again
    grid = frame(reader, times[-1])
    points = vtk_to_numpy(grid.GetPoints().GetData())
    np.testing.assert_allclose(points, last, rtol=0, atol=0)
    assert not np.array_equal(points, first)
    velocity = vtk_to_numpy(grid.GetPointData().GetArray("velocity"))
    np.testing.assert_allclose(velocity, velocity_last, rtol=0, atol=0)


@pytest.mark.parametrize("ranks", [1, 2])
def test_killed_run_is_readable_and_incomplete(tmp_path, ranks):
    out = tmp_path / "killed.h5"
    # many steps, so that the run is surely still going when it is killed
    steps = 100000
    args = ["-hc_nx", 20, "-hc_ny", 20, "-hc_steps", steps, "-hc_output_every", 5, "-hc_output", out]
    proc = subprocess.Popen(runs.command(args, ranks), cwd=tmp_path, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not out.exists():
            assert proc.poll() is None, f"hycloth exited ({proc.returncode}) before creating {out}"
            assert time.monotonic() < deadline, "no output file after 60 s"
            time.sleep(0.02)
        time.sleep(0.5)  # let it write some frames
        assert proc.poll() is None, "the run ended before it could be killed"
        groups = session_process_groups(proc.pid)
        assert sum(names.count("hycloth") for names in groups.values()) == ranks, groups
    finally:
        kill_run(proc)

    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 0
        assert f.attrs["steps"] == steps
        position = f["steps/000000/position"][()]
        assert position.shape == (400, 3)
        np.testing.assert_array_equal(position, f["mesh/rest_position"][()])
        frames = sorted(f["steps"].keys())
        assert len(frames) < steps // 5 + 1  # it did not get to the end
