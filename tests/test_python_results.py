"""hycloth.open on real runs of the executable (1 and 2 ranks): every field, read without MPI; and
clear errors for files that are truncated, foreign, empty, or from a run that did not finish."""
import shutil

import h5py
import numpy as np
import pytest

import hycloth
from conftest import run_hycloth

NX, NY, STEPS, EVERY, DT = 6, 5, 12, 5, 1e-3
RUN = ["-hc_nx", NX, "-hc_ny", NY, "-hc_steps", STEPS, "-hc_output_every", EVERY, "-hc_dt", DT]
FRAMES = [0, 5, 10, 12]


@pytest.fixture(scope="module", params=[1, 2], ids=["1rank", "2ranks"])
def real_run(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"results_{request.param}rank")
    out = tmp / "run.h5"
    run_hycloth(RUN + ["-hc_output", out], ranks=request.param, cwd=tmp)
    return request.param, out


def test_reads_every_field(real_run):
    ranks, path = real_run
    with hycloth.open(path) as run, h5py.File(path, "r") as f:
        # the run
        assert run.complete and run.particles == NX * NY and run.ranks == ranks
        assert run.integrator == "hybrid" and run.dt == pytest.approx(DT) and run.requested_steps == STEPS
        assert run.attrs["format"] == "hycloth 1" and run.attrs["output_every"] == EVERY
        assert run.options["hc_nx"] == str(NX) and run.options["hc_output_every"] == str(EVERY)
        assert f"-hc_nx {NX}" in run.options_text
        k0, u0 = run.initial_energies
        assert k0 == 0 and u0 == pytest.approx(f.attrs["initial_potential_energy"])
        # the mesh, with spring families
        mesh = run.mesh
        for name in ("rest_position", "mass", "springs", "spring_family", "quads", "pinned"):
            np.testing.assert_array_equal(getattr(mesh, name), f["mesh"][name][()].reshape(getattr(mesh, name).shape))
        assert mesh.rest_position.shape == (NX * NY, 3) and mesh.springs.shape[1] == 2
        assert list(mesh.pinned) == [0, NX - 1]
        assert len(mesh.springs_of("structural")) == (NX - 1) * NY + NX * (NY - 1)
        assert len(mesh.springs_of("shear")) == 2 * (NX - 1) * (NY - 1)
        assert len(mesh.springs_of(2)) == (NX - 2) * NY + NX * (NY - 2)
        # structural springs join grid neighbours: 1/(nx-1) apart along x, 1/(ny-1) along z
        structural = np.unique(mesh.rest_lengths()[mesh.spring_family == 0].round(12))
        np.testing.assert_allclose(structural, sorted({1 / (NX - 1), 1 / (NY - 1)}), rtol=1e-10)
        # the steps
        assert list(run.steps) == FRAMES
        np.testing.assert_allclose(run.times, np.array(FRAMES) * DT, rtol=1e-12)
        for k in FRAMES:
            np.testing.assert_array_equal(run.positions(k), f[f"steps/{k:06d}/position"][()])
            np.testing.assert_array_equal(run.velocities(k), f[f"steps/{k:06d}/velocity"][()])
        np.testing.assert_array_equal(run.positions(), run.positions(STEPS))  # default: the last
        np.testing.assert_array_equal(run.positions(0), mesh.rest_position)
        everything = run.all_positions()
        assert everything.shape == (len(FRAMES), NX * NY, 3)
        np.testing.assert_array_equal(everything[2], run.positions(10))
        assert run.all_velocities().shape == everything.shape
        # the stats table
        stats = run.stats
        assert len(stats) == STEPS and list(stats["step"]) == list(range(1, STEPS + 1))
        for field in ("kinetic_energy", "potential_energy", "implicit_particles", "ksp_iterations", "ksp_residual"):
            np.testing.assert_array_equal(stats[field], f["stats"][field][()])
        assert run.colliders == {} and not run.has_step_field("no_such_field")
        # the per-particle fields of every output step, in input order
        for k in FRAMES:
            np.testing.assert_array_equal(run.step_field("rank", k), f["steps"][f"{k:06d}"]["rank"][()])
            assert set(np.unique(run.step_field("rank", k))) == set(range(ranks))
            implicit = run.step_field("implicit", k)
            assert implicit.sum() == (stats["implicit_particles"][k - 1] if k else 0)
        assert "hycloth 1" in run.summary() and f"{NX * NY} particles" in run.summary()


def test_a_step_that_is_not_an_output_step_is_named(real_run):
    _, path = real_run
    with hycloth.open(path) as run:
        with pytest.raises(hycloth.ResultsError, match=r"no output step 7; it has steps 0, 5, 10, 12"):
            run.positions(7)


def test_rejects_a_truncated_file(real_run, tmp_path):
    _, path = real_run
    cut = tmp_path / "cut.h5"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(hycloth.ResultsError, match=r"cut\.h5 is an HDF5 file that cannot be opened, truncated or damaged"):
        hycloth.open(cut)


def test_rejects_a_foreign_hdf5_file(tmp_path):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.arange(10)
        f.attrs["format"] = "something else"
    with pytest.raises(hycloth.ResultsError, match=r"foreign\.h5 is not hycloth output: .*format = 'hycloth 1'"):
        hycloth.open(foreign)
    bare = tmp_path / "bare.h5"
    with h5py.File(bare, "w") as f:
        f["y"] = 1.0
    with pytest.raises(hycloth.ResultsError, match=r"bare\.h5 is not hycloth output"):
        hycloth.open(bare)


def test_rejects_files_that_are_not_hdf5(tmp_path):
    text, empty = tmp_path / "notes.h5", tmp_path / "empty.h5"
    text.write_text("not an HDF5 file at all\n")
    empty.write_bytes(b"")
    with pytest.raises(hycloth.ResultsError, match=r"notes\.h5 is not an HDF5 file"):
        hycloth.open(text)
    with pytest.raises(hycloth.ResultsError, match=r"empty\.h5 is an empty file"):
        hycloth.open(empty)
    with pytest.raises(FileNotFoundError, match=r"missing\.h5: no such file"):
        hycloth.open(tmp_path / "missing.h5")


def test_rejects_hycloth_output_with_a_part_missing(real_run, tmp_path):
    _, path = real_run
    broken = tmp_path / "broken.h5"
    shutil.copy(path, broken)
    with h5py.File(broken, "a") as f:
        del f["mesh/quads"]
    with pytest.raises(hycloth.ResultsError, match=r"broken\.h5 is incomplete or damaged hycloth output: it has no /mesh/quads"):
        hycloth.open(broken)


def test_a_run_that_did_not_finish(tmp_path):
    # one sweep cannot reach 1e-14: without the CG fallback the solve fails, the run stops, the
    # file says it is incomplete
    out = tmp_path / "failed.h5"
    proc = run_hycloth(["-hc_nx", 8, "-hc_ny", 8, "-hc_steps", 20, "-hc_output_every", 1, "-ksp_max_it", 1,
                        "-ksp_rtol", 1e-14, "-hc_ksp_fallback", "none", "-hc_output", out], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    with pytest.raises(hycloth.ResultsError, match=r"failed\.h5 is incomplete: its run did not finish .*allow_incomplete=True"):
        hycloth.open(out)
    with hycloth.open(out, allow_incomplete=True) as run:
        assert not run.complete
        assert run.steps[0] == 0 and run.steps[-1] < 20
        assert run.positions().shape == (64, 3)
        assert "INCOMPLETE" in run.summary()


def test_the_summary_says_what_the_large_step_options_did(tmp_path):
    # stiff springs at 1/30 s: SOR fails and CG takes over; with Newton iterations and a ball
    # dropped at that step, both show; a quiet run shows neither
    stiff = ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", 1 / 30, "-hc_steps", 5, "-hc_ks", 2500, "-hc_kc", 25000, "-hc_kshear", 1000, "-hc_kbend", 50]
    policy = stiff + ["-hc_solver", "auto"]
    stiff = stiff + ["-hc_solver", "ksp"]  # the paper's SOR every step: the CG fallback takes it on
    ball = ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", 1 / 30, "-hc_steps", 12, "-hc_effects", "gravity,sphere", "-hc_pins", "none",
            "-hc_orientation", "horizontal", "-hc_origin", "0,-0.5,0", "-hc_sphere_center", "0.5,0,-0.5", "-hc_newton_its", 5]
    summaries = {}
    for name, args in (("stiff", stiff), ("policy", policy), ("ball", ball), ("quiet", ["-hc_nx", NX, "-hc_ny", NY, "-hc_steps", STEPS])):
        run_hycloth(args + ["-hc_output", tmp_path / f"{name}.h5"], cwd=tmp_path)
        with hycloth.open(tmp_path / f"{name}.h5") as run:
            summaries[name] = run.summary()
    assert "solves taken on by the CG fallback" in summaries["stiff"]
    assert "steps solved by the stiff KSP" in summaries["policy"] and "fallback" not in summaries["policy"]
    assert "Newton iterations up to" in summaries["ball"] and "particles held on colliders in the solve" in summaries["ball"]
    assert not any(word in summaries["quiet"] for word in ("fallback", "Newton", "colliders", "stiff KSP"))
