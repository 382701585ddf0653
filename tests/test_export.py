"""python -m hycloth export (python/hycloth/export.py, docs/export.md) on real runs at 1 and 2 ranks:
every OBJ, PLY and VTU file, read back by meshio (OBJ and PLY also by trimesh, VTU and the .pvd
also by VTK's reader, ParaView's), holds the output's positions exactly, its faces as stored
(quads stay quads, a triangle mesh's triangles), and unit normals equal to the area-weighted face
normals by the faces' winding; the files are the selected output steps, named for them; Alembic
is refused with its reason; bad input is named; an interrupted export leaves no half file under a
frame's name."""
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zlib

import h5py
import meshio
import numpy as np
import pytest

import hycloth
from conftest import REPO, TIMEOUT, run_hycloth
from hycloth import export as export_module
from hycloth.__main__ import main
from hycloth.export import ExportError, export

PYTHON = REPO / "build" / "venv" / "bin" / "python"
NX, NY, STEPS, EVERY, DT = 6, 5, 12, 5, 1e-3
RUN = ["-hc_nx", NX, "-hc_ny", NY, "-hc_steps", STEPS, "-hc_output_every", EVERY, "-hc_dt", DT]
FRAMES = [0, 5, 10, 12]


@pytest.fixture(scope="module", params=[1, 2], ids=["1rank", "2ranks"])
def quad_run(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"export_{request.param}rank")
    run_hycloth(RUN + ["-hc_output", tmp / "run.h5"], ranks=request.param, cwd=tmp)
    return request.param, tmp / "run.h5"


@pytest.fixture(scope="module")
def triangle_run(tmp_path_factory):
    """The triangulated square of meshes/, on 2 ranks: its output's faces are /mesh/triangles."""
    tmp = tmp_path_factory.mktemp("export_triangles")
    run_hycloth(["-hc_mesh", REPO / "meshes" / "square_tri.obj", "-hc_pin_indices", "0,9", "-hc_steps", STEPS,
                 "-hc_output_every", EVERY, "-hc_output", tmp / "tri.h5"], ranks=2, cwd=tmp)
    return tmp / "tri.h5"


def cli(capsys, *args):
    """main() in this process: (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def stored(path):
    """What the output file holds: {step: (positions, velocities, time)}, the faces, the ranks."""
    with hycloth.open(path) as run:
        return {int(k): (run.positions(k), run.velocities(k), run.time(k)) for k in run.steps}, run.mesh.faces, run.ranks


def reference_normals(positions, faces):
    """Area-weighted vertex normals, computed another way than export's fan of triangles: a
    quad's vector area is half the cross product of its diagonals, a triangle's half that of
    two edges."""
    p = positions[faces]
    if faces.shape[1] == 4:
        area = 0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    else:
        area = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    summed = np.zeros_like(positions)
    for corner in range(faces.shape[1]):
        np.add.at(summed, faces[:, corner], area)
    return summed / np.linalg.norm(summed, axis=1)[:, None], area


def check_frame(points, faces, normals, positions, stored_faces):
    """A file read back: the output's positions exactly (within 0, so within 1e-12), its faces,
    unit normals that are the area-weighted face normals, on the side the faces' winding says."""
    assert points.shape == positions.shape and points.dtype == np.float64
    assert np.abs(points - positions).max() == 0.0
    np.testing.assert_array_equal(faces, stored_faces)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-12)
    reference, area = reference_normals(positions, stored_faces)
    np.testing.assert_allclose(normals, reference, rtol=0, atol=1e-12)
    for corner in range(stored_faces.shape[1]):  # every corner's normal on the face's front side
        assert (np.einsum("ij,ij->i", normals[stored_faces[:, corner]], area) > 0).all()


def listing(directory):
    """Every file in the directory, hidden ones (the temporaries) included."""
    return sorted(os.listdir(directory))


# -- the formats, read back

def test_obj_sequence_reads_back(quad_run, tmp_path, capsys):
    ranks, path = quad_run
    steps, faces, _ = stored(path)
    out = tmp_path / "frames"
    code, text, err = cli(capsys, "export", path, "--format", "obj", "-o", out)
    assert code == 0, err
    names = [f"run_{k:06d}.obj" for k in FRAMES]
    assert listing(out) == names  # one per output step, nothing else left
    assert f"Wrote 4 OBJ files, output steps 0 to {STEPS}: {out / names[0]} ... {names[-1]}" in text
    for k, name in zip(FRAMES, names):
        positions, _, time = steps[k]
        mesh = meshio.read(out / name)
        assert [block.type for block in mesh.cells] == ["quad"]
        check_frame(mesh.points, mesh.cells[0].data, mesh.point_data["obj:vn"], positions, faces)
        lines = (out / name).read_text().splitlines()
        assert lines[0] == f"# hycloth run run.h5, output step {k}, t = {time!r} s"
        assert sum(line.startswith("f ") for line in lines) == (NX - 1) * (NY - 1)
        corners = [token.split("//") for line in lines if line.startswith("f ") for token in line.split()[1:]]
        assert all(v == vn for v, vn in corners)  # each corner's normal is its vertex's


@pytest.mark.parametrize("ascii_", [False, True], ids=["binary", "ascii"])
def test_ply_frames_read_back(quad_run, tmp_path, capsys, ascii_):
    ranks, path = quad_run
    steps, faces, _ = stored(path)
    code, text, err = cli(capsys, "export", path, "--format", "ply", "-o", tmp_path, *(["--ascii"] if ascii_ else []))
    assert code == 0, err
    assert listing(tmp_path) == [f"run_{k:06d}.ply" for k in FRAMES]
    for k in FRAMES:
        file = tmp_path / f"run_{k:06d}.ply"
        mesh = meshio.read(file)
        assert [block.type for block in mesh.cells] == ["quad"]
        normals = np.stack([mesh.point_data[name] for name in ("nx", "ny", "nz")], axis=1)
        check_frame(mesh.points, mesh.cells[0].data, normals, steps[k][0], faces)
        data = file.read_bytes()
        header = data[:data.index(b"end_header\n") + len(b"end_header\n")].decode()
        kind = "ascii" if ascii_ else "binary_little_endian"
        assert header.startswith(f"ply\nformat {kind} 1.0\ncomment hycloth run run.h5, output step {k}")
        if not ascii_:  # doubles x y z nx ny nz, then a count byte and four ints per quad: nothing else
            assert len(data) == len(header) + NX * NY * 6 * 8 + (NX - 1) * (NY - 1) * (1 + 4 * 4)


def test_vtu_series_reads_back_in_meshio_and_vtk(quad_run, tmp_path, capsys):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    ranks, path = quad_run
    steps, faces, _ = stored(path)
    code, text, err = cli(capsys, "export", path, "--format", "vtu", "-o", tmp_path / "vtu")
    assert code == 0, err
    names = [f"run_{k:06d}.vtu" for k in FRAMES]
    assert listing(tmp_path / "vtu") == sorted(names + ["run.pvd"])
    assert f"Wrote {tmp_path / 'vtu' / 'run.pvd'} (the time series" in text
    with hycloth.open(path) as run:
        mass, pinned = run.mesh.mass, run.mesh.pinned
        fields = {k: {name: run.step_field(name, k) for name in ("rank", "implicit", "kappa")} for k in FRAMES}
    for k, name in zip(FRAMES, names):
        positions, velocities, _ = steps[k]
        mesh = meshio.read(tmp_path / "vtu" / name)
        assert [block.type for block in mesh.cells] == ["quad"]
        check_frame(mesh.points, mesh.cells[0].data, mesh.point_data["normal"], positions, faces)
        np.testing.assert_array_equal(mesh.point_data["velocity"], velocities)
        np.testing.assert_array_equal(mesh.point_data["mass"], mass)
        assert list(np.flatnonzero(mesh.point_data["pinned"])) == sorted(pinned)
        assert set(np.unique(mesh.point_data["rank"])) == set(range(ranks))
        for field, values in fields[k].items():  # the step's own per-particle datasets
            np.testing.assert_array_equal(mesh.point_data[field], values)
        strain = mesh.cell_data["strain"][0]
        assert strain.shape == (len(faces),)
        if k == 0:
            assert np.abs(strain).max() == 0  # at rest
        else:
            assert strain.max() > 1e-6  # hanging from two corners: stretched
        # VTK's own reader, the one ParaView uses
        reader = vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(tmp_path / "vtu" / name))
        reader.Update()
        grid = reader.GetOutput()
        assert grid.GetNumberOfPoints() == NX * NY and grid.GetNumberOfCells() == len(faces)
        np.testing.assert_array_equal(vtk_to_numpy(grid.GetPoints().GetData()), positions)
        assert {grid.GetCellType(i) for i in range(grid.GetNumberOfCells())} == {9}  # VTK_QUAD
    # the collection (VTK's wheel has no .pvd reader, ParaView's is its own): XML, a Collection of
    # every file with its time, in order, each path relative to the .pvd
    root = ET.parse(tmp_path / "vtu" / "run.pvd").getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    datasets = root.find("Collection").findall("DataSet")
    assert [d.get("file") for d in datasets] == names and {d.get("part") for d in datasets} == {"0"}
    assert [float(d.get("timestep")) for d in datasets] == [steps[k][2] for k in FRAMES]


def test_trimesh_reads_obj_and_ply(quad_run, tmp_path):
    try:
        import trimesh
    except ImportError:
        pytest.fail("trimesh is missing from build/venv: build/venv/bin/python -m pip install trimesh (scripts/setup installs it)")
    _, path = quad_run
    steps, faces, _ = stored(path)
    for format in ("obj", "ply"):
        done = export(path, tmp_path / format, format)
        for k, file in zip(FRAMES, done.files):
            positions = steps[k][0]
            mesh = trimesh.load_mesh(file, process=False)
            assert np.abs(mesh.vertices - positions).max() == 0.0
            reference, _ = reference_normals(positions, faces)
            np.testing.assert_allclose(mesh.vertex_normals, reference, rtol=0, atol=1e-12)
            # trimesh splits each quad into two triangles: the same corners, wound the same way
            assert len(mesh.faces) == 2 * len(faces)
            quad_triangles = {tuple(sorted(t)) for q in faces for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))} | \
                             {tuple(sorted(t)) for q in faces for t in ((q[1], q[2], q[3]), (q[1], q[3], q[0]))}
            assert {tuple(sorted(t)) for t in mesh.faces} <= quad_triangles
            p = positions[mesh.faces]
            triangle_normals = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
            assert (np.einsum("ij,ij->i", triangle_normals, reference[mesh.faces[:, 0]]) > 0).all()


def test_a_triangle_mesh_stays_triangles(triangle_run, tmp_path):
    steps, faces, _ = stored(triangle_run)
    assert faces.shape == (162, 3)
    for format in ("obj", "ply", "vtu"):
        done = export(triangle_run, tmp_path / format, format, steps=-1)
        assert done.steps == [STEPS] and len(done.files) == 1
        mesh = meshio.read(done.files[0])
        assert [block.type for block in mesh.cells] == ["triangle"]
        normals = {"obj": lambda m: m.point_data["obj:vn"], "vtu": lambda m: m.point_data["normal"],
                   "ply": lambda m: np.stack([m.point_data[n] for n in ("nx", "ny", "nz")], axis=1)}[format](mesh)
        check_frame(mesh.points, mesh.cells[0].data, normals, steps[STEPS][0], faces)


# -- which steps, which names

def test_selection_and_names(quad_run, tmp_path, capsys):
    _, path = quad_run
    steps, _, _ = stored(path)
    code, text, _ = cli(capsys, "export", path, "--format", "obj", "-o", tmp_path / "one", "--step", 5)
    assert code == 0 and listing(tmp_path / "one") == ["run_000005.obj"]
    assert f"Wrote {tmp_path / 'one' / 'run_000005.obj'} (step 5)" in text
    cli(capsys, "export", path, "--format", "obj", "-o", tmp_path / "last", "--step", -1)
    assert listing(tmp_path / "last") == [f"run_{STEPS:06d}.obj"]
    cli(capsys, "export", path, "--format", "ply", "-o", tmp_path / "every", "--every", 2)
    assert listing(tmp_path / "every") == ["run_000000.ply", "run_000010.ply", f"run_{STEPS:06d}.ply"]  # and the last
    (tmp_path / "pattern").mkdir()
    code, _, err = cli(capsys, "export", path, "--format", "obj", "-o", tmp_path / "pattern" / "{stem}-{frame:03d}.obj", "--every", 2)
    assert code == 0, err
    assert listing(tmp_path / "pattern") == ["run-000.obj", "run-001.obj", "run-002.obj"]
    assert meshio.read(tmp_path / "pattern" / "run-001.obj").points.tolist() == steps[10][0].tolist()
    code, text, _ = cli(capsys, "export", path, "--format", "vtu", "-o", tmp_path / "final.vtu", "--step", -1)
    assert code == 0 and (tmp_path / "final.vtu").is_file() and not (tmp_path / "run.pvd").exists()  # one file: no collection
    # no -o: beside the output file
    beside = tmp_path / "beside"
    beside.mkdir()
    shutil.copy(path, beside / "run.h5")
    code, _, _ = cli(capsys, "export", beside / "run.h5", "--format", "obj", "--all")
    assert code == 0 and listing(beside) == ["run.h5"] + [f"run_{k:06d}.obj" for k in FRAMES]
    # from Python: what was written, in step order
    with hycloth.open(path) as run:
        done = export(run, tmp_path / "api", "vtu", every=3)
    assert done.steps == [0, 12] and done.files == [str(tmp_path / "api" / f"run_{k:06d}.vtu") for k in (0, 12)]
    assert done.collection == str(tmp_path / "api" / "run.pvd")


def test_an_interrupted_export_leaves_no_half_file(quad_run, tmp_path, monkeypatch):
    _, path = quad_run
    export(path, tmp_path, "obj")
    before = {name: (tmp_path / name).read_bytes() for name in listing(tmp_path)}
    written = export_module.write_rows
    calls = []

    def interrupted(fh, row_format, array):  # the third frame stops half way through its vertices
        calls.append(row_format)
        if len(calls) == 7:
            written(fh, row_format, array[: len(array) // 2])
            raise KeyboardInterrupt
        written(fh, row_format, array)

    monkeypatch.setattr(export_module, "write_rows", interrupted)
    with pytest.raises(KeyboardInterrupt):
        export(path, tmp_path / "new", "obj")
    assert listing(tmp_path / "new") == ["run_000000.obj", "run_000005.obj"]  # the whole ones, and no temporary
    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        export(path, tmp_path, "obj")  # again over the earlier export: its frame 10 stays as it was
    assert {name: (tmp_path / name).read_bytes() for name in listing(tmp_path) if name != "new"} == before


# -- refused, with the reason

def test_alembic_is_refused_with_its_reason(quad_run, tmp_path, capsys):
    _, path = quad_run
    code, _, err = cli(capsys, "export", path, "--format", "abc", "-o", tmp_path / "abc")
    assert code == 1
    assert err.startswith("python -m hycloth export: error: --format abc: Alembic (.abc) cannot be written: no maintained Python binding")
    assert "--format obj" in err and "--format vtu" in err and "SQLAlchemy" in err
    assert listing(tmp_path) == []
    with pytest.raises(ExportError, match=r"Alembic \(\.abc\) cannot be written"):
        export(path, tmp_path, "abc")
    # the real entry point exits non-zero
    proc = subprocess.run([str(PYTHON), "-m", "hycloth", "export", str(path), "--format", "abc"],
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 1 and "Alembic (.abc) cannot be written" in proc.stderr and proc.stdout == ""


@pytest.mark.parametrize("args, message", [
    (["{tmp}/nothere.h5", "--format", "obj"], "nothere.h5: no such file"),
    (["{text}", "--format", "obj"], "notes.h5 is not an HDF5 file"),
    (["{run}", "--format", "obj", "--step", "7"], "--step 7: {run} has no output step 7; it has steps 0, 5, 10, 12"),
    (["{run}", "--format", "obj", "-o", "{tmp}/nodir/sub"], "-o {tmp}/nodir/sub: directory {tmp}/nodir does not exist"),
    (["{run}", "--format", "obj", "-o", "{tmp}/one.obj"], "-o {tmp}/one.obj: names one file, but 4 output steps are selected"),
    (["{run}", "--format", "obj", "-o", "{tmp}/x.ply", "--step", "5"], "-o {tmp}/x.ply: --format obj writes .obj files"),
    (["{run}", "--format", "obj", "-o", "{tmp}/f_{{nope}}.obj"], "-o {tmp}/f_{{nope}}.obj: not a pattern export can fill"),
    (["{run}", "--format", "obj", "-o", "{tmp}/{{stem}}.obj"], "the same name: name {{step}} or {{frame}} in it"),
    (["{run}", "--format", "obj", "-o", "{tmp}/frame_{{step}}.ply"], "--format obj writes .obj files; frame_0.ply is not one"),
    (["{run}", "--format", "vtu", "--ascii"], "--ascii: only PLY has an ASCII choice"),
    (["{incomplete}", "--format", "obj"], "its run did not finish (root attribute complete = 0"),
])
def test_bad_input_is_named(quad_run, tmp_path, capsys, args, message):
    _, path = quad_run
    text = tmp_path / "notes.h5"
    text.write_text("hello\n")
    incomplete = tmp_path / "incomplete.h5"
    shutil.copy(path, incomplete)
    with h5py.File(incomplete, "a") as f:
        f.attrs["complete"] = 0
    fill = dict(tmp=tmp_path, run=path, text=text, incomplete=incomplete)
    code, out, err = cli(capsys, "export", *[a.format(**fill) for a in args])
    assert code == 1 and out == ""
    assert err.startswith("python -m hycloth export: error: ") and message.format(**fill) in err
    assert sorted(listing(tmp_path)) == ["incomplete.h5", "notes.h5"]  # nothing written


def test_bad_arguments_are_named_by_argparse(quad_run, capsys):
    _, path = quad_run
    for args, named in ((["--format", "stl"], "--format"), (["--format", "obj", "--every", "0"], "--every"),
                        (["--format", "obj", "--step", "5", "--every", "2"], "not allowed with"),
                        ([], "--format")):
        with pytest.raises(SystemExit) as exit_:
            main(["export", str(path), *args])
        assert exit_.value.code == 2
        assert named in capsys.readouterr().err


def test_bad_input_from_python(quad_run, tmp_path):
    _, path = quad_run
    for kwargs, message in ((dict(steps=[]), "no output step selected"), (dict(steps=[5, 5]), "selected twice"),
                            (dict(every=0), "at least 1"), (dict(steps=5, every=2), "not both"),
                            (dict(format="stl"), "unknown format"), (dict(format="obj", binary=False), "only PLY")):
        kwargs.setdefault("format", "obj")
        with pytest.raises(ExportError, match=message):
            export(path, tmp_path, **kwargs)
    assert listing(tmp_path) == []
    # an incomplete file exports with allow_incomplete / --incomplete
    incomplete = tmp_path / "incomplete.h5"
    shutil.copy(path, incomplete)
    with h5py.File(incomplete, "a") as f:
        f.attrs["complete"] = 0
    with pytest.raises(hycloth.ResultsError, match="did not finish"):
        export(incomplete, tmp_path / "out", "obj")
    assert len(export(incomplete, tmp_path / "out", "obj", allow_incomplete=True).files) == len(FRAMES)


def test_a_step_that_blew_up_is_refused(quad_run, tmp_path, capsys):
    _, path = quad_run
    blown = tmp_path / "blown.h5"
    shutil.copy(path, blown)
    with h5py.File(blown, "a") as f:  # a NaN at the last step, with its checksum, as a blow-up leaves it
        dataset = f[f"steps/{STEPS:06d}/position"]
        data = dataset[()]
        data[3, 1] = np.nan
        dataset[...] = data
        dataset.attrs["crc32"] = np.uint32(zlib.crc32(np.ascontiguousarray(data)))
    code, _, err = cli(capsys, "export", blown, "--format", "obj", "-o", tmp_path / "out")
    assert code == 1 and f"{blown}: output step {STEPS} has positions that are not finite (the run blew up)" in err
    assert listing(tmp_path / "out") == [f"blown_{k:06d}.obj" for k in FRAMES[:-1]]  # the steps before it


def test_help_from_the_command_line():
    def run(*args):
        proc = subprocess.run([str(PYTHON), "-m", "hycloth", *args], capture_output=True, text=True, timeout=TIMEOUT)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout
    assert "export" in run("--help")
    text = run("export", "--help")
    assert all(word in text for word in ("--format", "obj", "ply", "vtu", "abc", "-o", "--step", "--every", "--all",
                                         "--ascii", "{step}", "{frame}", "Alembic", "Blender", "ParaView"))
