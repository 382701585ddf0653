"""The Wavefront OBJ meshes in meshes/, made reproducibly (docs/meshes.md):

  square_quad.obj  10 x 10 vertices, 1 m square, 81 quads: the grid of -hc_nx 10 -hc_ny 10,
                   vertex j*10 + i + 1 at (i/9, 0, -j/9), so -hc_pin_indices 0,9 are its top corners
  square_tri.obj   the same vertices, each quad split into two triangles along alternating
                   diagonals (162 triangles)
  disk.obj         a disk of radius 0.5 m in the x-y plane, centre (vertex 1) and 6 rings of
                   6, 12, ..., 36 vertices joined into 216 triangles: a mesh that is no grid

Coordinates are written to round-trip exactly (Python's repr), computed as the grid computes them.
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


if __name__ == "__main__":
    main()
