"""hycloth.Cloth.from_mesh: a mesh meshio reads (OBJ, Gmsh, VTU, ...) becomes a cloth through
set_faces (ClothSetFaces), with the checks of a -hc_mesh file. Runs tests/api_driver.py under
mpiexec at 1 and 2 ranks (this process never starts MPI)."""
import json
import pickle

import meshio
import numpy as np
import pytest
from hycloth import runs

from conftest import REPO

DRIVER = REPO / "tests" / "api_driver.py"
OPTIONS = {"hc_dt": 2e-3, "ksp_rtol": 1e-12, "hc_pin_indices": "0,1", "hc_output": "none"}
STEPS = 15
# one triangle's edge in three triangles; a tetrahedron; a mesh of lines only
NON_MANIFOLD = ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], [("triangle", [[0, 1, 2], [1, 0, 3], [0, 1, 4]])])
TETRA = ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [("tetra", [[0, 1, 2, 3]])])
LINES = ([[0, 0, 0], [1, 0, 0]], [("line", [[0, 1]])])


@pytest.fixture(scope="module", params=[1, 2], ids=["1rank", "2ranks"])
def results(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"from_mesh_{request.param}")
    # the OBJ square as meshio writes it in VTU: another format, the same mesh
    vtu = tmp / "square_quad.vtu"
    meshio.write(vtu, meshio.read(REPO / "meshes" / "square_quad.obj"))
    files = {"obj": REPO / "meshes" / "square_quad.obj", "tri": REPO / "meshes" / "square_tri.obj",
             "msh": REPO / "meshes" / "gmsh_drape.msh"}
    scenarios = [["meshio_mesh", {"key": name, "options": OPTIONS, "path": str(path), "steps": STEPS}] for name, path in files.items()]
    scenarios += [["meshio_refused", {"key": name, "points": points, "cells": cells}]
                  for name, (points, cells) in (("non_manifold", NON_MANIFOLD), ("tetra", TETRA), ("lines", LINES))]
    scenarios += [["meshio_mesh", {"key": "vtu", "options": OPTIONS, "path": str(files["obj"]), "read": str(vtu), "steps": STEPS}]]
    spec, out = tmp / "spec.json", tmp / "results.pickle"
    spec.write_text(json.dumps({"scenarios": scenarios}))
    proc = runs.run([DRIVER, spec, out], request.param, cwd=tmp, exe=[runs.PYTHON])
    assert proc.returncode == 0, proc.describe()
    got = pickle.loads(out.read_bytes())
    assert got["ranks"] == request.param
    return got


MESHES = {"obj": "square_quad.obj", "tri": "square_tri.obj", "msh": "gmsh_drape.msh", "vtu": "square_quad.obj"}


@pytest.mark.parametrize("name", ["obj", "tri", "msh", "vtu"])
def test_a_mesh_meshio_reads_steps_as_the_file_does(results, name):
    """vtu: square_quad.obj written by meshio as VTU, given by from_mesh, against the OBJ file"""
    r = results[name]
    assert r["given_counts"] == r["filed_counts"]
    assert r["filed_counts"][0] > 50
    assert np.abs(r["given"] - r["filed"]).max() <= 1e-12
    # the cloth moved: the comparison is of a trajectory, not of the rest state
    assert np.abs(r["filed"] - meshio.read(REPO / "meshes" / MESHES[name]).points).max() > 1e-4


def test_a_non_manifold_mesh_is_refused_by_the_files_check(results):
    r = results["non_manifold"]
    assert r["type"] == "Error", r
    assert "ClothSetFaces" in r["message"] and "3 faces" in r["message"], r["message"]


def test_cells_that_are_not_faces_are_refused_by_name(results):
    assert results["tetra"]["type"] == "ValueError" and "'tetra'" in results["tetra"]["message"], results["tetra"]
    assert results["lines"]["type"] == "ValueError" and "no triangle or quad cells" in results["lines"]["message"], results["lines"]
