"""Mesh input from Gmsh files (-hc_mesh name.msh, docs/meshes.md): meshes/gmsh_drape.msh is the
generator's and its scene runs from any directory; a mesh Gmsh makes here (triangles and quads,
two physical groups), saved in format 4.1 and 2.2, is the same cloth as the same mesh written as
OBJ, to the last bit of its springs and masses and to 1e-12 m after 40 steps at 1 and 2 ranks; a
hand-written file with sparse tags, several blocks, parametric nodes, ignored points and unknown
sections gives particles in node order, the faces' corners, the groups' materials and pins; and
every bad file stops the run before any output, naming the file, the line and the element or
node."""
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import REPO, TIMEOUT, petsc_error_message, run_hycloth
from test_bad_input import assert_failed_cleanly, assert_no_output
from test_mesh_input import FAMILIES, last_positions, run_mesh, springs_by_family  # the OBJ tests' readers of a run

MESHES = REPO / "meshes"
TIGHT = ["-ksp_rtol", "1e-12"]

# -- a test-side reader of the two formats (nodes in file order, triangles and quads), written
#    again from Gmsh's description of them, to write the same mesh as OBJ


def read_msh(path):
    """(node tags in file order, their coordinates as the file's words, faces as lists of node tags, version)"""
    lines = [line.split() for line in path.read_text().splitlines()]
    version = lines[1][0]
    tags, coords, faces = [], [], []
    i = 0
    while i < len(lines):
        head = lines[i][0] if lines[i] else ""
        if head == "$Nodes" and version == "4.1":
            blocks = int(lines[i + 1][0])
            i += 2
            for _ in range(blocks):
                n = int(lines[i][3])
                tags += [int(lines[i + 1 + k][0]) for k in range(n)]
                coords += [lines[i + 1 + n + k][:3] for k in range(n)]
                i += 1 + 2 * n
        elif head == "$Nodes":
            n = int(lines[i + 1][0])
            for k in range(n):
                tags.append(int(lines[i + 2 + k][0]))
                coords.append(lines[i + 2 + k][1:4])
            i += 2 + n
        elif head == "$Elements" and version == "4.1":
            blocks = int(lines[i + 1][0])
            i += 2
            for _ in range(blocks):
                kind, n = int(lines[i][2]), int(lines[i][3])
                if kind in (2, 3):
                    faces += [[int(w) for w in lines[i + 1 + k][1:]] for k in range(n)]
                i += 1 + n
        elif head == "$Elements":
            n = int(lines[i + 1][0])
            for k in range(n):
                words = [int(w) for w in lines[i + 2 + k]]
                if words[1] in (2, 3):
                    faces.append(words[3 + words[2]:])
            i += 2 + n
        else:
            i += 1
    return tags, coords, faces, version


def write_obj_of(msh, obj):
    """The mesh of msh as OBJ: vertex p + 1 is its p-th node, coordinates as the file's words"""
    tags, coords, faces, _ = read_msh(msh)
    index = {t: p for p, t in enumerate(tags)}
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in coords)
    text += "".join("f " + " ".join(str(index[t] + 1) for t in face) + "\n" for face in faces)
    obj.write_text(text)


# Gmsh makes a square with a hole and a collar around it, the collar in quads (recombined), the
# rest in triangles, and saves it in both formats; run in a process of its own (the gmsh wheel
# brings its own libraries)
GMSH_SCRIPT = r"""
import math, sys
import gmsh
gmsh.initialize(readConfigFiles=False)
gmsh.option.setNumber("General.Terminal", 0)
occ = gmsh.model.occ
ring, _ = occ.cut([(2, occ.addDisk(0.5, 0, 0, 0.25, 0.25))], [(2, occ.addDisk(0.5, 0, 0, 0.1, 0.1))])
cloth, _ = occ.cut([(2, occ.addRectangle(0, -0.5, 0, 1, 1))], [(2, occ.addDisk(0.5, 0, 0, 0.25, 0.25))])
occ.fragment(cloth, ring)
occ.synchronize()
tags = [t for _, t in gmsh.model.getEntities(2)]
collar = [t for t in tags if abs(occ.getMass(2, t) - math.pi * (0.25 ** 2 - 0.1 ** 2)) < 1e-6]
gmsh.model.addPhysicalGroup(2, [t for t in tags if t not in collar], name="cloth")
gmsh.model.addPhysicalGroup(2, collar, name="collar")
gmsh.model.mesh.setRecombine(2, collar[0])
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.1)
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
gmsh.write(sys.argv[1])
gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
gmsh.write(sys.argv[2])
gmsh.finalize()
"""


@pytest.fixture(scope="module")
def gmsh_meshes(tmp_path_factory):
    """The Gmsh-made mesh in format 4.1 and 2.2, and the OBJ of each"""
    d = tmp_path_factory.mktemp("gmsh")
    msh41, msh22 = d / "holed_41.msh", d / "holed_22.msh"
    subprocess.run([sys.executable, "-c", GMSH_SCRIPT, msh41, msh22], check=True, capture_output=True, timeout=TIMEOUT)
    write_obj_of(msh41, d / "holed_41.obj")
    write_obj_of(msh22, d / "holed_22.obj")
    return d


def assert_same_mesh(a, b):
    """Two output files of one cloth: the same particles, springs (in order), masses and faces"""
    with h5py.File(a, "r") as f, h5py.File(b, "r") as g:
        for name in ("rest_position", "mass", "springs", "spring_family", "pinned"):
            np.testing.assert_array_equal(f["mesh"][name][()], g["mesh"][name][()], err_msg=name)
        kind = "quads" if "quads" in f["mesh"] else "triangles"
        np.testing.assert_array_equal(f["mesh"][kind][()], g["mesh"][kind][()])


# -- the shipped mesh and its scene

def test_gmsh_drape_is_the_generators(tmp_path):
    subprocess.run([sys.executable, REPO / "scripts" / "make_meshes.py", "--out-dir", tmp_path],
                   check=True, capture_output=True, timeout=TIMEOUT)
    assert (tmp_path / "gmsh_drape.msh").read_text() == (MESHES / "gmsh_drape.msh").read_text(), \
        "meshes/gmsh_drape.msh is not what scripts/make_meshes writes"


@pytest.mark.parametrize("ranks", [1, 2])
def test_gmsh_drape_scene_runs_from_anywhere(tmp_path, ranks):
    # the scene names its mesh as it lies next to it; the run is in another directory
    out = tmp_path / "drape.h5"
    run_hycloth(["-options_file_yaml", MESHES / "gmsh_drape.yaml", "-hc_steps", 60, "-hc_output_every", 30, "-hc_output", out],
                ranks=ranks, cwd=tmp_path)
    tags, coords, faces, version = read_msh(MESHES / "gmsh_drape.msh")
    assert version == "4.1" and len(tags) <= 2000 and all(len(face) == 3 for face in faces)
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 1 and f.attrs["particles"] == len(tags)
        np.testing.assert_array_equal(f["mesh/rest_position"][()], np.array(coords, dtype=float))
        np.testing.assert_array_equal(f["mesh/triangles"][()], np.array(faces) - 1)  # tags 1..N in order
        x = f["steps/000060/position"][()]
        assert np.all(np.isfinite(x)) and x[:, 2].max() < -1e-3  # it falls


def test_relative_mesh_found_nowhere_is_named_as_given(tmp_path):
    scene = tmp_path / "scenes" / "lost.yaml"
    scene.parent.mkdir()
    scene.write_text("hc_mesh: nowhere.msh\nhc_steps: 1\n")
    proc = run_hycloth(["-options_file_yaml", scene, "-hc_output", tmp_path / "out.h5"], cwd=tmp_path, check=False)
    message = " ".join(petsc_error_message(assert_failed_cleanly(proc)))
    assert "-hc_mesh nowhere.msh: cannot open the mesh file" in message, message


# -- Gmsh's own files: format 4.1 and 2.2 are the OBJ of the same mesh

@pytest.mark.parametrize("ranks", [1, 2])
def test_gmsh_formats_are_the_obj(tmp_path, gmsh_meshes, ranks):
    args = ["-hc_steps", 40, "-hc_output_every", 40, "-hc_pin_indices", "0,1"] + TIGHT
    runs = {name: run_mesh(tmp_path, gmsh_meshes / name, args, ranks, name=name + ".h5")
            for name in ("holed_41.msh", "holed_22.msh", "holed_41.obj", "holed_22.obj")}
    tags, _, faces, _ = read_msh(gmsh_meshes / "holed_41.msh")
    assert {len(face) for face in faces} == {3, 4} and 100 < len(tags) < 2000  # a mixed mesh
    for version in ("41", "22"):
        assert_same_mesh(runs[f"holed_{version}.msh"], runs[f"holed_{version}.obj"])
        np.testing.assert_allclose(last_positions(runs[f"holed_{version}.msh"]), last_positions(runs[f"holed_{version}.obj"]), rtol=0, atol=1e-12)
    # the two formats list the same nodes: the same cloth, node for node by tag
    tags22 = read_msh(gmsh_meshes / "holed_22.msh")[0]
    order = [tags22.index(t) for t in tags]
    with h5py.File(runs["holed_41.msh"], "r") as f, h5py.File(runs["holed_22.msh"], "r") as g:
        np.testing.assert_array_equal(f["mesh/rest_position"][()], g["mesh/rest_position"][()][order])
        np.testing.assert_allclose(f["mesh/mass"][()], g["mesh/mass"][()][order], rtol=1e-14)
    with h5py.File(runs["holed_41.msh"], "r") as f:
        assert np.abs(last_positions(runs["holed_41.msh"]) - f["mesh/rest_position"][()]).max() > 1e-3  # it fell


def test_gmsh_groups_take_materials(tmp_path, gmsh_meshes):
    """The physical group "collar" is a region: -hc_region1_mass_scale 2 doubles its particles' masses"""
    tags, _, _, _ = read_msh(gmsh_meshes / "holed_41.msh")
    for version in ("41", "22"):
        mesh = gmsh_meshes / f"holed_{version}.msh"
        plain = run_mesh(tmp_path, mesh, ["-hc_steps", 1], name="plain.h5")
        region = run_mesh(tmp_path, mesh, ["-hc_steps", 1, "-hc_regions", 1, "-hc_region1_group", "collar", "-hc_region1_mass_scale", 2],
                          name="region.h5")
        with h5py.File(plain, "r") as f, h5py.File(region, "r") as g:
            ratio = g["mesh/mass"][()] / f["mesh/mass"][()]
            x = f["mesh/rest_position"][()]
        r = np.hypot(x[:, 0] - 0.5, x[:, 1])
        assert set(np.round(ratio, 12)) == {1.0, 2.0}
        np.testing.assert_array_equal(ratio[r < 0.25 - 1e-9], 2.0)  # inside the collar's outer circle
        np.testing.assert_array_equal(ratio[r > 0.25 + 1e-9], 1.0)


# -- a hand-written file: what the reader takes from each section

# sparse tags in two node blocks (the second parametric), a point element (ignored), two
# triangles of surface 1 (physical group 7, "left") and a quad of surface 2 (no group), a
# physical name of a curve (ignored) and a section this reader does not know (skipped)
HAND_41 = """$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
1 3 "rim"
2 7 "left"
$EndPhysicalNames
$Entities
1 1 2 0
1 0 0 0 0
1 0 0 0 2 0 0 1 3 2 1 -1
1 0 0 0 1 1 0 1 7 3 1 2 3
2 1 0 0 2 1 0 0 2 3 4
$EndEntities
$Comments
anything 1 2 3 $Nodes
$EndComments
$Nodes
2 6 10 60
2 1 0 4
30
10
20
40
1 1 0
0 0 0
1 0 0
0 1 0
2 2 1 2
60
50
2 0 0 0.5 0.5
2 1 0 0.5 0.6
$EndNodes
$Elements
3 4 1 9
0 1 15 1
9 10
2 1 2 2
5 10 20 30
6 10 30 40
2 2 3 1
1 20 60 50 30
$EndElements
"""
# the same mesh in format 2.2 (CRLF line ends, tabs)
HAND_22 = ("$MeshFormat\r\n2.2 0 8\r\n$EndMeshFormat\r\n$PhysicalNames\r\n1\r\n2 7 \"left\"\r\n$EndPhysicalNames\r\n"
           "$Nodes\r\n6\r\n30 1 1 0\r\n10 0 0 0\r\n20\t1 0 0\r\n40 0 1 0\r\n60 2 0 0\r\n50 2 1 0\r\n$EndNodes\r\n"
           "$Elements\r\n4\r\n9 15 2 0 1 10\r\n5 2 2 7 1 10 20 30\r\n6 2 2 7 1 10 30 40\r\n1 3 2 0 2 20 60 50 30\r\n$EndElements\r\n")
HAND_X = [[1, 1, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]]  # in node order: tags 30, 10, 20, 40, 60, 50
HAND_TRIANGLES = [[1, 2, 0], [1, 0, 3], [2, 4, 5], [2, 5, 0]]  # the two triangles, then the quad split along its corners 0-2
HAND_OBJ = "".join(f"v {x} {y} {z}\n" for x, y, z in HAND_X) + "f 2 3 1\nf 2 1 4\nf 3 5 6 1\n"


def test_hand_written_file(tmp_path):
    files = {"hand_41.msh": HAND_41, "hand_22.msh": HAND_22, "hand.obj": HAND_OBJ}
    for name, text in files.items():
        (tmp_path / name).write_bytes(text.encode())
    args = ["-hc_steps", 20, "-hc_output_every", 20, "-hc_pin_indices", 0] + TIGHT
    runs = {name: run_mesh(tmp_path, tmp_path / name, args, name=name + ".h5") for name in files}
    with h5py.File(runs["hand_41.msh"], "r") as f:
        np.testing.assert_array_equal(f["mesh/rest_position"][()], np.array(HAND_X, dtype=float))  # particle p: the p-th node
        np.testing.assert_array_equal(f["mesh/triangles"][()], np.array(HAND_TRIANGLES))
        assert list(f["mesh/pinned"][()]) == [0]  # -hc_pin_indices 0: the first node, tag 30
        np.testing.assert_array_equal(f["steps/000020/position"][0], HAND_X[0])
        assert f["mesh/mass"][()].sum() == pytest.approx(0.2 * 2.0, rel=1e-14)  # the default density x 2 m^2
    for name in ("hand_22.msh", "hand.obj"):
        assert_same_mesh(runs["hand_41.msh"], runs[name])
        np.testing.assert_array_equal(last_positions(runs["hand_41.msh"]), last_positions(runs[name]))
    # group 7 is "left": its faces' corners (particles 0 to 3) take the region's material
    for name in ("hand_41.msh", "hand_22.msh"):
        out = run_mesh(tmp_path, tmp_path / name, ["-hc_steps", 1, "-hc_regions", 1, "-hc_region1_group", "left", "-hc_region1_mass_scale", 3],
                       name="left.h5")
        with h5py.File(out, "r") as g, h5py.File(runs[name], "r") as f:
            np.testing.assert_allclose(g["mesh/mass"][()] / f["mesh/mass"][()], [3, 3, 3, 3, 1, 1], rtol=1e-14)
    # a group the file does not have is named
    proc = run_hycloth(["-hc_mesh", tmp_path / "hand_41.msh", "-hc_regions", 1, "-hc_region1_group", "rim", "-hc_output", "none"],
                       cwd=tmp_path, check=False)
    message = " ".join(petsc_error_message(assert_failed_cleanly(proc)))
    assert "-hc_region1_group rim" in message and "no such group" in message, message


# -- bad files: a clear error naming the file, the line and the element or node, before any output

SQUARE_22 = ("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 1 1 0\n4 0 1 0\n$EndNodes\n"
             "$Elements\n2\n1 2 2 0 1 1 2 3\n2 2 2 0 1 1 3 4\n$EndElements\n")  # lines 1-15: nodes on 6-9, elements on 13-14
SQUARE_41 = ("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n2 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n"
             "$Elements\n1 2 1 2\n2 1 2 2\n1 1 2 3\n2 1 3 4\n$EndElements\n")  # coordinates on lines 11-14, elements on 19-20


def edit(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


def cut(text, lines):
    return "".join(text.splitlines(keepends=True)[:lines])


# (id, file text, line the message points at (None: the file), words it must name)
BAD_FILES = [
    ("truncated_nodes", cut(SQUARE_22, 7), 7, ["ends", "in $Nodes, node 3 of 4"]),
    ("truncated_elements_41", cut(SQUARE_41, 19), 19, ["ends", "in $Elements, element 2 of 2"]),
    ("tetrahedron", edit(edit(SQUARE_22, "\n2\n1 2", "\n3\n1 2"), "1 3 4\n", "1 3 4\n3 4 2 0 1 1 2 3 4\n"), 15,
     ["element 3", "tetrahedron", "surface"]),
    ("tetrahedron_41", edit(SQUARE_41, "2 1 2 2\n", "3 1 4 2\n"), 19, ["element 1", "tetrahedron"]),
    ("second_order_triangle", edit(SQUARE_22, "1 2 2 0 1 1 2 3", "1 9 2 0 1 1 2 3 4 1 2 3"), 13,
     ["element 1", "second-order", "Mesh.ElementOrder"]),
    ("degenerate_face", edit(SQUARE_22, "3 1 1 0", "3 2 0 0"), 13, ["element 1", "degenerate", "nodes 1 2 3", "area"]),
    ("repeated_node", edit(SQUARE_22, "1 2 2 0 1 1 2 3", "1 2 2 0 1 1 2 2"), 13, ["element 1", "degenerate", "node 2", "twice"]),
    ("non_manifold_edge", edit(edit(edit(SQUARE_22, "\n4\n1 0 0 0", "\n5\n1 0 0 0"), "4 0 1 0\n", "4 0 1 0\n5 0 0 1\n"),
                               "\n2\n1 2 2 0 1 1 2 3\n2 2 2 0 1 1 3 4\n", "\n3\n1 2 2 0 1 1 2 3\n2 2 2 0 1 1 2 4\n3 2 2 0 1 2 1 5\n"), 16,
     ["element 3", "the edge between nodes 1 and 2", "3 faces", "elements 1, 2, 3", "non-manifold"]),
    ("missing_node", edit(SQUARE_22, "2 2 2 0 1 1 3 4", "2 2 2 0 1 1 3 9"), 14, ["element 2", "node 9", "$Nodes"]),
    ("missing_node_41", edit(SQUARE_41, "2 1 3 4\n", "2 1 3 7\n"), 20, ["element 2", "node 7", "$Nodes"]),
    ("duplicate_tag", edit(SQUARE_22, "4 0 1 0", "2 0 1 0"), 9, ["node tag 2", "twice", "line 7"]),
    ("coincident_nodes", edit(edit(edit(SQUARE_22, "\n4\n1 0 0 0", "\n5\n1 0 0 0"), "4 0 1 0\n", "4 0 0 0\n5 0 1 0\n"),
                              "2 2 2 0 1 1 3 4", "2 2 2 0 1 4 3 5"), 9, ["node 4", "from node 1", "(line 6)", "duplicate"]),
    ("unused_node", edit(edit(SQUARE_22, "\n4\n1 0 0 0", "\n5\n1 0 0 0"), "4 0 1 0\n", "4 0 1 0\n5 3 3 3\n"), 10, ["node 5", "no face"]),
    ("binary", edit(SQUARE_22, "2.2 0 8", "2.2 1 8"), 2, ["binary", "ASCII"]),
    ("format_4_0", edit(SQUARE_22, "2.2 0 8", "4 0 8"), 2, ["format version 4", "4.1", "2.2"]),
    ("not_gmsh", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1, ["$MeshFormat"]),
    ("fewer_nodes_than_declared", edit(SQUARE_22, "\n4\n1 0 0 0", "\n5\n1 0 0 0"), 10, ["'$EndNodes'", "node 5 of 5"]),
    ("more_nodes_than_declared", edit(SQUARE_22, "\n4\n1 0 0 0", "\n3\n1 0 0 0"), 9, ["'4'", "$EndNodes"]),
    ("coordinate_text", edit(SQUARE_22, "3 1 1 0", "3 1 abc 0"), 8, ["'abc'", "coordinate", "node 3 of 4"]),
    ("coordinate_nan", edit(SQUARE_41, "1 1 0\n", "1 nan 0\n"), 13, ["'nan'", "finite"]),
    ("no_surface_elements", edit(SQUARE_22, "1 2 2 0 1 1 2 3\n2 2 2 0 1 1 3 4", "1 1 2 0 1 1 2\n2 1 2 0 1 2 3"), None,
     ["no triangles or quadrangles", "2 elements", "4 nodes"]),
]


def assert_msh_message(message_lines, path, line, words):
    where = f"-hc_mesh {path}, line {line}" if line else f"-hc_mesh {path}:"
    hits = [m for m in message_lines if where in m]
    assert hits, f"no error message line names '{where}'; message was:\n" + "\n".join(message_lines)
    assert any(all(w in m for w in words) for m in hits), f"the message does not name {words}:\n" + "\n".join(hits)
    if line:  # the line number is whole: line 1 is not line 13
        assert any(re.search(re.escape(where) + r"[,:]", m) for m in hits), "\n".join(hits)


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("case", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_bad_file_is_rejected(tmp_path, case, ranks):
    _, text, line, words = case
    mesh = tmp_path / "bad.msh"
    mesh.write_text(text)
    out = tmp_path / "out.h5"
    proc = run_hycloth(["-hc_mesh", mesh, "-hc_steps", 5, "-hc_output", out], ranks=ranks, cwd=tmp_path, check=False)
    message = petsc_error_message(assert_failed_cleanly(proc))
    assert_msh_message(message, mesh, line, words)
    assert not out.exists()
    assert_no_output(tmp_path)


def test_good_squares_are_good(tmp_path):
    # the bad files' base meshes are fine: each case's error is its edit's
    for name, text in (("square_22.msh", SQUARE_22), ("square_41.msh", SQUARE_41)):
        (tmp_path / name).write_text(text)
        out = run_mesh(tmp_path, tmp_path / name, ["-hc_steps", 2], name=name + ".h5")
        with h5py.File(out, "r") as f:
            assert f.attrs["particles"] == 4 and f["mesh/triangles"].shape == (2, 3)


@pytest.mark.parametrize("ranks", [1, 2])
def test_missing_msh_is_named(tmp_path, ranks):
    mesh = tmp_path / "no_such.msh"
    proc = run_hycloth(["-hc_mesh", mesh, "-hc_output", tmp_path / "out.h5"], ranks=ranks, cwd=tmp_path, check=False)
    assert_msh_message(petsc_error_message(assert_failed_cleanly(proc)), mesh, None, ["cannot open"])
