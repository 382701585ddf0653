"""Mesh input from Wavefront OBJ files (-hc_mesh, docs/meshes.md): the meshes in meshes/ are the
generator's; a quad mesh equal to the grid gives the grid's springs, masses and motion; triangle
and mixed meshes give the springs of the documented rule, masses that add up to density x area,
the same positions at 1 and 2 ranks, and an XDMF file VTK opens; the OBJ syntax the reader
accepts; and every bad file stops the run before any output, naming the file and the line."""
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest
from vtkmodules.vtkIOXdmf2 import vtkXdmfReader

import hycloth
from conftest import REPO, TIMEOUT, petsc_error_message, run_hycloth
from hycloth.render import render_png
from test_bad_input import assert_failed_cleanly, assert_no_output

MESHES = REPO / "meshes"
SQUARE_QUAD, SQUARE_TRI, DISK = MESHES / "square_quad.obj", MESHES / "square_tri.obj", MESHES / "disk.obj"
N = 10  # the squares are 10 x 10 vertices, 1 m
TIGHT = ["-ksp_rtol", "1e-12"]
FAMILIES = ("structural", "shear", "bending")


# -- helpers

def read_obj(path):
    """(vertices (nv, 3), faces as lists of 0-based corners) of a plain OBJ file (v and f lines, absolute indices)."""
    vertices, faces = [], []
    for line in path.read_text().splitlines():
        words = line.split()
        if words and words[0] == "v":
            vertices.append([float(w) for w in words[1:4]])
        elif words and words[0] == "f":
            faces.append([int(w.split("/")[0]) - 1 for w in words[1:]])
    return np.array(vertices), faces


def pair(a, b):
    return (min(a, b), max(a, b))


def expected_springs(faces):
    """The rule of docs/meshes.md, written again from its text: {family: set of pairs}."""
    edges = {}
    for f, face in enumerate(faces):
        for k in range(len(face)):
            edges.setdefault(pair(face[k], face[(k + 1) % len(face)]), []).append(f)
    structural = set(edges)
    shear = {pair(face[0], face[2]) for face in faces if len(face) == 4} | \
            {pair(face[1], face[3]) for face in faces if len(face) == 4}
    shear -= structural
    bending = set()
    for (a, b), (fa, fb) in ((e, fs) for e, fs in edges.items() if len(fs) == 2):
        for w in (a, b):
            other = b if w == a else a
            ends = []
            for face in (faces[fa], faces[fb]):
                k = face.index(w)
                prev, nxt = face[k - 1], face[(k + 1) % len(face)]
                ends.append(nxt if prev == other else prev)
            if ends[0] != ends[1]:
                bending.add(pair(*ends))
    bending -= structural | shear
    return {"structural": structural, "shear": shear, "bending": bending}


def triangle_area(x, a, b, c):
    return 0.5 * np.linalg.norm(np.cross(x[b] - x[a], x[c] - x[a]))


def expected_masses(x, faces, density):
    """Each face gives each corner an equal share of its area (a quad's area: half the cross
    product of its diagonals)."""
    mass = np.zeros(len(x))
    for face in faces:
        if len(face) == 3:
            area = triangle_area(x, *face)
        else:
            area = 0.5 * np.linalg.norm(np.cross(x[face[2]] - x[face[0]], x[face[3]] - x[face[1]]))
        mass[face] += density * area / len(face)
    return mass


def springs_by_family(f):
    springs, family = np.sort(f["mesh/springs"][()], axis=1), f["mesh/spring_family"][()]
    return {name: set(map(tuple, springs[family == k].tolist())) for k, name in enumerate(FAMILIES)}


def run_mesh(tmp_path, mesh, args=(), ranks=1, name="run.h5"):
    return run_hycloth(["-hc_mesh", mesh, *args], ranks, tmp_path, output=tmp_path / name).output


def last_positions(path):
    with h5py.File(path, "r") as f:
        assert f.attrs["complete"] == 1
        last = max(f["steps"], key=int)
        return f[f"steps/{last}/position"][()]


# -- the meshes of meshes/

def test_meshes_are_the_generators(tmp_path):
    subprocess.run([sys.executable, REPO / "scripts" / "make_meshes.py", "--out-dir", tmp_path],
                   check=True, capture_output=True, timeout=TIMEOUT)
    for name in ("square_quad.obj", "square_tri.obj", "disk.obj"):
        assert (tmp_path / name).read_text() == (MESHES / name).read_text(), f"meshes/{name} is not what scripts/make_meshes writes"


# -- a quad mesh is the grid

@pytest.mark.parametrize("ranks", [1, 2])
def test_quad_mesh_is_the_grid(tmp_path, ranks):
    run = ["-hc_steps", 100, "-hc_output_every", 50] + TIGHT
    grid = tmp_path / "grid.h5"
    run_hycloth(run + ["-hc_nx", N, "-hc_ny", N, "-hc_output", grid], ranks=ranks, cwd=tmp_path)
    mesh = run_mesh(tmp_path, SQUARE_QUAD, run + ["-hc_pin_indices", "0,9"], ranks=ranks)
    with h5py.File(grid, "r") as g, h5py.File(mesh, "r") as m:
        # the counts of the grid's formulas, and the very same springs family by family
        assert m.attrs["springs_structural"] == (N - 1) * N + N * (N - 1)
        assert m.attrs["springs_shear"] == 2 * (N - 1) * (N - 1)
        assert m.attrs["springs_bending"] == (N - 2) * N + N * (N - 2)  # the grid's skip-one springs
        assert springs_by_family(m) == springs_by_family(g)
        np.testing.assert_array_equal(m["mesh/rest_position"][()], g["mesh/rest_position"][()])
        np.testing.assert_allclose(m["mesh/mass"][()], g["mesh/mass"][()], rtol=1e-14)
        np.testing.assert_array_equal(m["mesh/quads"][()], g["mesh/quads"][()])
        assert "triangles" not in m["mesh"]
        np.testing.assert_array_equal(m["mesh/pinned"][()], g["mesh/pinned"][()])  # 0,9 = top_left,top_right
    # and the same motion (spring order differs, so round-off does)
    np.testing.assert_allclose(last_positions(mesh), last_positions(grid), rtol=0, atol=1e-10)


# -- triangle and mixed meshes

def test_triangle_mesh_springs_and_masses(tmp_path):
    out = run_mesh(tmp_path, SQUARE_TRI, ["-hc_steps", 1, "-hc_density", 0.3, "-hc_pin_indices", "0,9"])
    x, faces = read_obj(SQUARE_TRI)
    expected = expected_springs(faces)
    with h5py.File(out, "r") as f:
        assert springs_by_family(f) == expected
        assert f.attrs["springs_structural"] == 2 * (N - 1) * N + (N - 1) ** 2  # every edge, diagonals too
        assert f.attrs["springs_shear"] == 0
        assert f.attrs["springs_bending"] == len(expected["bending"]) > 0
        np.testing.assert_array_equal(f["mesh/triangles"][()], np.array(faces))
        assert "quads" not in f["mesh"]
        mass = f["mesh/mass"][()]
        np.testing.assert_allclose(mass, expected_masses(x, faces, 0.3), rtol=1e-13)
        assert mass.sum() == pytest.approx(0.3 * 1.0, rel=1e-13)  # density x the 1 m^2 square
        np.testing.assert_array_equal(f["mesh/rest_position"][()], x)


def test_mixed_mesh_is_stored_as_triangles(tmp_path):
    # a 3 x 3 vertex square of 0.5 m cells: two quads on top, four triangles below
    mesh = tmp_path / "mixed.obj"
    vertices = "".join(f"v {0.5 * i} 0 {-0.5 * j}\n" for j in range(3) for i in range(3))
    mesh.write_text(vertices + "f 1 2 5 4\nf 2 3 6 5\nf 4 5 8\nf 4 8 7\nf 5 6 9\nf 5 9 8\n")
    out = run_mesh(tmp_path, mesh, ["-hc_steps", 1, "-hc_density", 1])
    x, faces = read_obj(mesh)
    def one(pairs):  # pairs in the file's numbering, from 1
        return {pair(a - 1, b - 1) for a, b in pairs}

    with h5py.File(out, "r") as f:
        springs = springs_by_family(f)
        assert springs == expected_springs(faces)
        # by hand, from the rule
        assert springs["structural"] == one([(1, 2), (2, 3), (4, 5), (5, 6), (7, 8), (8, 9), (1, 4), (2, 5), (3, 6),
                                             (4, 7), (5, 8), (6, 9), (4, 8), (5, 9)])
        assert springs["shear"] == one([(1, 5), (2, 4), (2, 6), (3, 5)])
        assert springs["bending"] == one([(1, 3), (4, 6), (1, 8), (2, 8), (2, 9), (3, 9), (5, 7), (6, 8), (4, 9)])
        # the quads split along their corners 0-2, in file order
        np.testing.assert_array_equal(f["mesh/triangles"][()], np.array(
            [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]]))
        mass = f["mesh/mass"][()]
        np.testing.assert_allclose(mass, expected_masses(x, faces, 1.0), rtol=1e-14)
        assert mass[4] == pytest.approx(0.25)  # the centre: 1/4 of two quads, 1/3 of three triangles
        assert mass.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("mesh", [SQUARE_TRI, DISK], ids=["square_tri", "disk"])
def test_triangle_mesh_runs_alike_on_1_and_2_ranks(tmp_path, mesh):
    args = ["-hc_steps", 200, "-hc_output_every", 100, "-hc_pin_indices", "0,9"] + TIGHT
    one = run_mesh(tmp_path, mesh, args, ranks=1, name="one.h5")
    two = run_mesh(tmp_path, mesh, args, ranks=2, name="two.h5")
    x1, x2 = last_positions(one), last_positions(two)
    assert np.all(np.isfinite(x1))
    with h5py.File(one, "r") as f:
        rest = f["mesh/rest_position"][()]
        assert np.abs(x1 - rest).max() > 1e-2  # it fell
        np.testing.assert_array_equal(x1[[0, 9]], rest[[0, 9]])  # but not its pins
    with h5py.File(two, "r") as f:
        assert f.attrs["ranks"] == 2 and set(np.unique(f["steps/000200/rank"][()])) == {0, 1}
    np.testing.assert_allclose(x2, x1, rtol=0, atol=1e-10)


def test_disk_mass_and_initial_stretch(tmp_path):
    out = run_mesh(tmp_path, DISK, ["-hc_steps", 1, "-hc_pin_indices", 0, "-hc_initial_stretch", 1.1])
    x, faces = read_obj(DISK)
    area = sum(triangle_area(x, *face) for face in faces)
    assert area == pytest.approx(np.pi * 0.25, rel=0.03)  # a 216-triangle disk of radius 0.5
    with h5py.File(out, "r") as f:
        assert f["mesh/mass"][()].sum() == pytest.approx(0.2 * area, rel=1e-13)  # the default density
        centroid = x.mean(axis=0)
        np.testing.assert_allclose(f["steps/000000/position"][()], centroid + 1.1 * (x - centroid), rtol=0, atol=1e-15)
        assert list(f["mesh/pinned"][()]) == [0]


def test_uniform_mass(tmp_path):
    out = run_mesh(tmp_path, DISK, ["-hc_steps", 1, "-hc_mass", 0.002])
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(f["mesh/mass"][()], np.full(127, 0.002))
        assert len(f["mesh/pinned"][()]) == 0  # no named pins with a mesh: none unless -hc_pin_indices


def test_xdmf_of_a_triangle_mesh_opens_in_vtk(tmp_path):
    out = run_mesh(tmp_path, SQUARE_TRI, ["-hc_steps", 10, "-hc_output_every", 5, "-hc_pin_indices", "0,9"])
    reader = vtkXdmfReader()
    reader.SetFileName(str(out.with_suffix(".xmf")))
    reader.Update()
    grid = reader.GetOutputDataObject(0)
    if grid.IsA("vtkMultiBlockDataSet"):
        grid = grid.GetBlock(0)
    _, faces = read_obj(SQUARE_TRI)
    assert grid.GetNumberOfPoints() == N * N
    assert grid.GetNumberOfCells() == len(faces) == 2 * (N - 1) ** 2
    assert all(grid.GetCellType(c) == 5 for c in range(grid.GetNumberOfCells()))  # VTK_TRIANGLE
    assert [grid.GetCell(7).GetPointId(k) for k in range(3)] == faces[7]


# -- the OBJ the reader accepts

PLAIN = "v 0 0 0\nv 1 0 0\nv 1 0 -1\nv 0 0 -1\nv 2 0 0\nv 2 0 -1\nf 1 2 3 4\nf 2 5 6\nf 2 6 3\n"
# the same mesh, dressed up: comments, blank lines, CRLF, w, texture coordinates and normals,
# groups, objects, smoothing, materials, the corner forms i/t, i//n, i/t/n and relative indices
DRESSED = ("# a mesh\r\n\r\nmtllib cloth.mtl\r\no cloth\r\ng left\r\n"
           "v 0 0 0 1\r\nv 1 0 0\r\nv 1 0 -1 1.0\r\nv 0 0 -1   # trailing comment\r\n"
           "vt 0 0\r\nvt 1 0\r\nvn 0 1 0\r\nusemtl linen\r\ns 1\r\n"
           "f 1/1 2/2 3/1 4/2\r\ng right\r\ns off\r\n\tv 2 0 0\r\nv 2 0 -1\r\n"
           "f 2//1 -2//1 -1//1\r\nf 2/1/1 6/2/1 -4/1/1\r\n")


def test_dressed_obj_is_the_plain_one(tmp_path):
    plain, dressed = tmp_path / "plain.obj", tmp_path / "dressed.obj"
    plain.write_text(PLAIN)
    dressed.write_bytes(DRESSED.encode())
    a = run_mesh(tmp_path, plain, ["-hc_steps", 1], name="plain.h5")
    b = run_mesh(tmp_path, dressed, ["-hc_steps", 1], name="dressed.h5")
    with h5py.File(a, "r") as f, h5py.File(b, "r") as g:
        for name in ("rest_position", "mass", "springs", "spring_family", "triangles"):
            np.testing.assert_array_equal(f["mesh"][name][()], g["mesh"][name][()])
        assert f["mesh/triangles"].shape == (4, 3)  # one quad split, two triangles
        assert springs_by_family(f)["shear"] == {(0, 2), (1, 3)}


def test_separate_pieces_and_the_merge_tolerance(tmp_path):
    # two triangles 1e-6 m apart: two pieces, fine at the default tolerance (1e-9 of the diagonal)
    mesh = tmp_path / "pieces.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 0 -1\nv 1.000001 0 0\nv 2 0 0\nv 2 0 -1\nf 1 2 3\nf 4 5 6\n")
    out = run_mesh(tmp_path, mesh, ["-hc_steps", 5, "-hc_pin_indices", "0,4"])
    assert np.all(np.isfinite(last_positions(out)))
    # a looser tolerance calls them duplicates, naming both
    bad_out = tmp_path / "bad.h5"
    proc = run_hycloth(["-hc_mesh", mesh, "-hc_mesh_merge_tolerance", "1e-5", "-hc_output", bad_out],
                       cwd=tmp_path, check=False)
    message = petsc_error_message(assert_failed_cleanly(proc))
    assert_mesh_message(message, mesh, 4, ["vertex", "4", "2", "(line 2)", "1e-05", "duplicate"])
    assert not bad_out.exists()


def test_grid_options_warn_with_a_mesh(tmp_path):
    proc = run_hycloth(["-hc_mesh", SQUARE_TRI, "-hc_nx", 5, "-hc_width", 2, "-hc_steps", 1, "-hc_output", "none"], cwd=tmp_path)
    for option in ("-hc_nx", "-hc_width"):
        assert proc.stdout.count(f"WARNING: {option} does not apply with -hc_mesh") == 1, proc.stdout


# -- reading and drawing results of triangle meshes in Python

def test_python_reads_and_draws_triangle_meshes(tmp_path):
    tri = run_mesh(tmp_path, DISK, ["-hc_steps", 20, "-hc_output_every", 10, "-hc_pin_indices", 0], name="tri.h5")
    quad = run_mesh(tmp_path, SQUARE_QUAD, ["-hc_steps", 1, "-hc_pin_indices", "0,9"], name="quad.h5")
    with hycloth.open(tri) as run, h5py.File(tri, "r") as f:
        mesh = run.mesh
        assert mesh.face_size == 3 and mesh.face_kind == "triangles"
        np.testing.assert_array_equal(mesh.faces, f["mesh/triangles"][()])
        with pytest.raises(AttributeError, match=r"triangles, not quads: use mesh\.faces"):
            mesh.quads
        assert "216 triangles" in run.summary()
        png = tmp_path / "disk.png"
        assert render_png(run, png, coloring="strain", size=(480, 360)) == 20
        assert png.stat().st_size > 10_000
        render_png(run, tmp_path / "implicit.png", coloring="implicit", size=(480, 360))
    with hycloth.open(quad) as run:
        assert run.mesh.face_size == 4
        np.testing.assert_array_equal(run.mesh.quads, run.mesh.faces)
        assert run.mesh.quads.shape == ((N - 1) ** 2, 4)


# -- bad files: a clear error naming the file and the line, before any output

V3 = "v 0 0 0\nv 1 0 0\nv 0 0 -1\n"
HEAD = "# a bad mesh\n\n"  # every case below starts with these two lines: line numbers count them
# (id, file text after HEAD, line the message points at (None: the whole file), words it must name)
BAD_FILES = [
    ("no_faces", V3, None, ["no", "faces", "3", "vertices"]),
    ("index_zero", V3 + "f 1 2 0\n", 6, ["index", "0"]),
    ("index_past_end", V3 + "f 1 2 4\n", 6, ["index", "4", "3", "vertices"]),
    ("relative_before_first", V3 + "f -1 -2 -4\n", 6, ["-4", "before", "first"]),
    ("coordinate_nan", "v 0 0 0\nv 1 nan 0\nv 0 0 -1\nf 1 2 3\n", 4, ["'nan'", "finite"]),
    ("coordinate_inf", "v 0 0 0\nv 1e999 0 0\nv 0 0 -1\nf 1 2 3\n", 4, ["'1e999'", "finite"]),
    ("coordinate_text", "v 0 0 0\nv 1 zero 0\nv 0 0 -1\nf 1 2 3\n", 4, ["'zero'", "number"]),
    ("vertex_short", "v 0 0\n", 3, ["2", "values"]),
    ("repeated_vertex", V3 + "f 1 2 2\n", 6, ["degenerate", "2", "twice"]),
    ("zero_area_triangle", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", 6, ["degenerate", "1 2 3", "area"]),
    ("zero_area_quad", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 2 0 -1\nf 1 2 3 4\n", 7, ["degenerate", "1 2 3 4", "area"]),
    ("duplicate_vertices", V3 + "v 1e-12 0 0\nf 1 2 3\nf 4 2 3\n", 6, ["vertex", "4", "1", "(line 3)", "duplicate"]),
    ("unused_vertex", V3 + "v 5 5 5\nf 1 2 3\n", 6, ["vertex", "4", "no", "face"]),
    ("non_manifold_edge", V3 + "v 0 0 1\nv 0 1 0\nf 1 2 3\nf 1 2 4\nf 2 1 5\n", 10,
     ["vertices 1 and 2", "3", "faces", "8", "9", "10", "non-manifold"]),
    ("face_given_twice", V3 + "f 1 2 3\nf 3 2 1\n", 7, ["same", "vertices", "line 6"]),
    ("polygon", V3 + "v 1 0 -1\nv 2 0 -2\nf 1 2 4 3 5\n", 8, ["5", "vertices", "triangles", "quads"]),
    ("two_corners", V3 + "f 1 2\n", 6, ["3", "4", "2"]),
    ("bad_corner", V3 + "f 1/ 2 3\n", 6, ["'1/'"]),
    ("unknown_keyword", V3 + "f 1 2 3\nl 1 2\n", 7, ["keyword", "'l'"]),
]


def has_token(line, word):
    return re.search(r"(?<![\w.'])" + re.escape(word) + r"(?![\w'])", line) is not None or \
        (not word[0].isalnum() and word in line)


def assert_mesh_message(message_lines, path, line, words):
    """A line of the error message starts at the file (and the line) and names every word."""
    where = f"-hc_mesh {path}, line {line}:" if line else f"-hc_mesh {path}:"
    hits = [m for m in message_lines if where in m]
    assert hits, f"no error message line names '{where}'; message was:\n" + "\n".join(message_lines)
    assert any(all(has_token(m, w) for w in words) for m in hits), (
        f"the message does not name {words}:\n" + "\n".join(hits))


def failing_run(tmp_path, args, ranks=1):
    out = tmp_path / "out.h5"
    proc = run_hycloth(["-hc_steps", 5, "-hc_output", out] + [str(a) for a in args], ranks=ranks, cwd=tmp_path, check=False)
    message = petsc_error_message(assert_failed_cleanly(proc))
    assert message, f"no PETSc error message:\n{proc.stdout}{proc.stderr}"
    assert not out.exists()
    assert_no_output(tmp_path)
    return message


def case_params():
    # every rank reads its own chunk of the file (src/model/obj_read.c): at 2 and 3 ranks the bad
    # line, and the lines a check needs, fall in different chunks, and the message must not change
    return [pytest.param(case, ranks, id=f"{case[0]}-{ranks}rank{'s' if ranks > 1 else ''}") for ranks in (1, 2, 3) for case in BAD_FILES]


@pytest.mark.parametrize("case, ranks", case_params())
def test_bad_file_is_rejected(tmp_path, case, ranks):
    _, text, line, words = case
    mesh = tmp_path / "bad.obj"
    mesh.write_text(HEAD + text)
    assert_mesh_message(failing_run(tmp_path, ["-hc_mesh", mesh], ranks), mesh, line, words)


@pytest.mark.parametrize("ranks", [1, 3])
@pytest.mark.parametrize("text", ["", HEAD], ids=["no_bytes", "comments_only"])
def test_empty_file_is_rejected(tmp_path, text, ranks):
    mesh = tmp_path / "empty.obj"
    mesh.write_text(text)
    assert_mesh_message(failing_run(tmp_path, ["-hc_mesh", mesh], ranks), mesh, None, ["empty"])


@pytest.mark.parametrize("ranks", [1, 2])
def test_missing_file_is_named(tmp_path, ranks):
    mesh = tmp_path / "no_such_mesh.obj"
    message = failing_run(tmp_path, ["-hc_mesh", mesh], ranks)
    assert_mesh_message(message, mesh, None, ["cannot", "open"])


# (id, arguments besides -hc_mesh square_tri.obj, the option the message names, the value)
BAD_OPTIONS = [
    ("merge_tolerance_negative", ["-hc_mesh_merge_tolerance", "-1"], "-hc_mesh_merge_tolerance", "-1"),
    ("named_pins", ["-hc_pins", "top_left"], "-hc_pins", "top_left"),
    ("pin_index_past_end", ["-hc_pin_indices", "100"], "-hc_pin_indices", "100"),
]


@pytest.mark.parametrize("case", BAD_OPTIONS, ids=[c[0] for c in BAD_OPTIONS])
def test_bad_option_with_a_mesh(tmp_path, case):
    _, args, option, value = case
    message = failing_run(tmp_path, ["-hc_mesh", SQUARE_TRI] + args)
    assert any(has_token(m, option) and has_token(m, value) for m in message), "\n".join(message)


def test_mesh_option_needs_a_file_name(tmp_path):
    message = failing_run(tmp_path, ["-hc_mesh"])
    assert any("-hc_mesh needs a value" in m for m in message), "\n".join(message)
