"""The meshes in meshes/ (Wavefront OBJ, and one Gmsh file), made reproducibly (docs/meshes.md):

  square_quad.obj  10 x 10 vertices, 1 m square, 81 quads: the grid of -hc_nx 10 -hc_ny 10,
                   vertex j*10 + i + 1 at (i/9, 0, -j/9), so -hc_pin_indices 0,9 are its top corners
  square_tri.obj   the same vertices, each quad split into two triangles along alternating
                   diagonals (162 triangles)
  disk.obj         a disk of radius 0.5 m in the x-y plane, centre (vertex 1) and 6 rings of
                   6, 12, ..., 36 vertices joined into 216 triangles: a mesh that is no grid

  gmsh_drape.msh   a 1 m square in the x-y plane (x 0..1, y -0.5..0.5) with a round hole of
                   radius 0.1 m at its centre, meshed by Gmsh into unstructured triangles; the
                   ring 0.1 < r < 0.2 around the hole is the physical group "collar", the rest
                   "cloth" (Gmsh format 4.1, for meshes/gmsh_drape.yaml)

Coordinates are written to round-trip exactly (Python's repr), computed as the grid computes them.
The Gmsh mesh is the gmsh package's (build/venv has the version scripts/setup installs): another
Gmsh version may place the nodes differently.
"""
import argparse
import math
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def square_vertices(n, size=1.0):
    d = size / (n - 1)
    return [(i * d, 0.0, 0.0 - j * d) for j in range(n) for i in range(n)]


def square_quads(n):
    """Corners (0-based) of each quad, in the grid's order: (i,j), (i+1,j), (i+1,j+1), (i,j+1)."""
    return [(j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i) for j in range(n - 1) for i in range(n - 1)]


def square_triangles(n):
    """Each quad split along one diagonal, the other one in the next quad (a checkerboard)."""
    triangles = []
    for k, (a, b, c, d) in enumerate(square_quads(n)):
        i, j = k % (n - 1), k // (n - 1)
        triangles += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    return triangles


def disk(rings=6, radius=0.5):
    """Centre, then ring r (1..rings) of 6r vertices at radius r/rings; neighbouring rings zipped
    into triangles by angle, counterclockwise seen from +z."""
    vertices, ring_start = [(0.0, 0.0, 0.0)], [0]
    for r in range(1, rings + 1):
        ring_start.append(len(vertices))
        n = 6 * r
        vertices += [(radius * r / rings * math.cos(2 * math.pi * k / n),
                      radius * r / rings * math.sin(2 * math.pi * k / n), 0.0) for k in range(n)]
    triangles = [(0, 1 + k, 1 + (k + 1) % 6) for k in range(6)]
    for r in range(2, rings + 1):
        n_in, n_out = 6 * (r - 1), 6 * r
        inner = [ring_start[r - 1] + k for k in range(n_in)]
        outer = [ring_start[r] + k for k in range(n_out)]
        i = j = 0
        while i < n_in or j < n_out:
            # advance along the ring whose next vertex comes first by angle (exact: compare fractions)
            if i == n_in or (j < n_out and (j + 1) * n_in <= (i + 1) * n_out):
                triangles.append((inner[i % n_in], outer[j], outer[(j + 1) % n_out]))
                j += 1
            else:
                triangles.append((inner[i], outer[j % n_out], inner[(i + 1) % n_in]))
                i += 1
    return vertices, triangles


def write_obj(path, comment, vertices, faces):
    lines = [f"# {line}" for line in comment.splitlines()]
    lines.append(f"# {len(vertices)} vertices, {len(faces)} faces; written by scripts/make_meshes")
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(c + 1) for c in face) for face in faces]
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}: {len(vertices)} vertices, {len(faces)} faces")


def gmsh_drape(path, hole=0.1, collar=0.2, size=0.035):
    """The square with a hole of gmsh_drape.yaml, its collar a group of its own: Gmsh's OpenCASCADE
    kernel cuts the shapes, the mesh is first-order triangles of at most `size` m, nodes and
    elements numbered from 1 in the file's order."""
    try:
        import gmsh  # only this mesh needs it
    except ImportError as e:
        raise SystemExit(f"scripts/make_meshes: {path.name} needs the gmsh package in build/venv (scripts/setup installs it): {e}")

    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("gmsh_drape")
        occ = gmsh.model.occ
        square = occ.addRectangle(0, -0.5, 0, 1, 1)
        ring, _ = occ.cut([(2, occ.addDisk(0.5, 0, 0, collar, collar))], [(2, occ.addDisk(0.5, 0, 0, hole, hole))])
        cloth, _ = occ.cut([(2, square)], [(2, occ.addDisk(0.5, 0, 0, collar, collar))])
        occ.fragment(cloth, ring)  # one mesh across the circle r = collar
        occ.synchronize()
        surfaces = [tag for _, tag in gmsh.model.getEntities(2)]
        area = {tag: occ.getMass(2, tag) for tag in surfaces}
        collar_tags = [t for t in surfaces if abs(area[t] - math.pi * (collar ** 2 - hole ** 2)) < 1e-6]
        assert len(collar_tags) == 1 and len(surfaces) == 2, (surfaces, area)
        gmsh.model.addPhysicalGroup(2, [t for t in surfaces if t not in collar_tags], name="cloth")
        gmsh.model.addPhysicalGroup(2, collar_tags, name="collar")
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
        gmsh.option.setNumber("Mesh.ElementOrder", 1)
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.renumberNodes()
        gmsh.model.mesh.renumberElements()
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 0)
        gmsh.write(str(path))
        nodes = len(gmsh.model.mesh.getNodes()[0])
    finally:
        gmsh.finalize()
    print(f"wrote {path}: {nodes} nodes, Gmsh {gmsh.__version__}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out-dir", type=Path, default=REPO / "meshes", help="where to write (default: meshes/)")
    args = parser.parse_args()
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    n = 10
    write_obj(out / "square_quad.obj", "1 m square, 10 x 10 vertices, quads: the grid of -hc_nx 10 -hc_ny 10 (x-z plane, row 0 on top)",
              square_vertices(n), square_quads(n))
    write_obj(out / "square_tri.obj", "1 m square, 10 x 10 vertices, each quad split into two triangles (alternating diagonals)",
              square_vertices(n), square_triangles(n))
    vertices, triangles = disk()
    write_obj(out / "disk.obj", "disk of radius 0.5 m in the x-y plane: centre (vertex 1) and 6 rings, triangles",
              vertices, triangles)
    gmsh_drape(out / "gmsh_drape.msh")


if __name__ == "__main__":
    main()
