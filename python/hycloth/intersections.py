"""Exact check that no two non-adjacent faces of a cloth intersect (issue 18's correctness test).

Every display face is split into triangles (a quad a, b, c, d into a, b, c and a, c, d). Every pair
of triangles that share no vertex is tested, brute force over all pairs (a bounding-box prefilter
drops pairs whose boxes are apart, which cannot intersect), so it misses nothing a broad phase
could miss. Two triangles cross when an edge of one passes through the other: the edge's ends lie
strictly on opposite sides of the other's plane, and the edge passes strictly inside its three
sides. Each side test is the sign of an orientation determinant (the signed volume of four points).

Touching is not crossing, consistently: a determinant whose magnitude is within its round-off
bound counts as zero, and a zero sign never makes a crossing. So triangles meeting at a point or
along a segment of their boundaries, an edge lying in the other's plane, and coplanar triangles
(even overlapping ones) are reported as not crossing; only a crossing every sign of which is
certain in floating point is reported. Cloth layers that pass through each other cross properly
in all but a measure-zero set of states, so the convention hides no real crossing.
"""

from __future__ import annotations

import numpy as np

# Shewchuk's static bound for orient3d with its differences taken from the fourth point,
# (7 + 56 eps) eps times the permanent, rounded up
_ORIENT_BOUND = 7.772e-16

# pairs tested at once: memory of a few arrays of (chunk, 3) doubles
_CHUNK = 1 << 17


def triangles(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The display faces as triangles: (nt, 3) particle indices and (nt,) the face of each.

    faces is (nf, 3) triangles or (nf, 4) quads; a quad row with -1 last is a triangle.
    """
    faces = np.asarray(faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] not in (3, 4):
        raise ValueError(f"faces must be (nf, 3) or (nf, 4) particle indices, not shape {faces.shape}")
    index = np.arange(len(faces))
    if faces.shape[1] == 3:
        return faces.copy(), index
    quad = faces[:, 3] >= 0
    first = faces[:, :3]
    second = faces[quad][:, [0, 2, 3]]
    return np.concatenate([first, second]), np.concatenate([index, index[quad]])


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The sign (-1, 0, 1) of det[a - d, b - d, c - d] for rows of points; 0 within round-off."""
    ad, bd, cd = a - d, b - d, c - d
    m1 = bd[:, 1] * cd[:, 2] - bd[:, 2] * cd[:, 1]
    m2 = bd[:, 2] * cd[:, 0] - bd[:, 0] * cd[:, 2]
    m3 = bd[:, 0] * cd[:, 1] - bd[:, 1] * cd[:, 0]
    det = ad[:, 0] * m1 + ad[:, 1] * m2 + ad[:, 2] * m3
    permanent = (
        np.abs(ad[:, 0]) * (np.abs(bd[:, 1] * cd[:, 2]) + np.abs(bd[:, 2] * cd[:, 1]))
        + np.abs(ad[:, 1]) * (np.abs(bd[:, 2] * cd[:, 0]) + np.abs(bd[:, 0] * cd[:, 2]))
        + np.abs(ad[:, 2]) * (np.abs(bd[:, 0] * cd[:, 1]) + np.abs(bd[:, 1] * cd[:, 0]))
    )
    sign = np.sign(det)
    sign[np.abs(det) <= _ORIENT_BOUND * permanent] = 0
    return sign


def _edges_cross(p: np.ndarray, q: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Whether segment p-q passes strictly through the interior of triangle tri (k, 3, 3)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    sp, sq = _orient(a, b, c, p), _orient(a, b, c, q)
    across = sp * sq < 0
    s1, s2, s3 = _orient(p, q, a, b), _orient(p, q, b, c), _orient(p, q, c, a)
    inside = (s1 != 0) & (s1 == s2) & (s2 == s3)
    return across & inside


def _triangles_cross(ta: np.ndarray, tb: np.ndarray) -> np.ndarray:
    """Whether triangles ta[k] and tb[k] (k, 3, 3) cross: an edge of one through the other."""
    hit = np.zeros(len(ta), dtype=bool)
    for first, second in ((ta, tb), (tb, ta)):
        for e in range(3):
            hit |= _edges_cross(first[:, e], first[:, (e + 1) % 3], second)
    return hit


def candidate_pairs(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i < j) of triangles that share no vertex."""
    i, j = np.triu_indices(len(tris), 1)
    shared = np.zeros(len(i), dtype=bool)
    for u in range(3):
        for w in range(3):
            shared |= tris[i, u] == tris[j, w]
    return i[~shared], j[~shared]


def crossings(x: np.ndarray, faces: np.ndarray, pairs: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The pairs of display faces (face_a < face_b) with crossing triangles, (n, 2), sorted.

    x: (np, 3) positions; faces: (nf, 3) or (nf, 4) particle indices (a quad's two triangles are
    a, b, c and a, c, d). pairs: candidate_pairs of the faces' triangles, when many frames of one
    mesh are checked (they depend on the faces only).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"x must be (np, 3) positions, not shape {x.shape}")
    tris, face_of = triangles(faces)
    if len(tris) and (tris.min() < 0 or tris.max() >= len(x)):
        raise ValueError(f"faces name particles outside 0..{len(x) - 1}")
    i, j = candidate_pairs(tris) if pairs is None else pairs
    corners = x[tris]  # (nt, 3, 3)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    found = []
    for start in range(0, len(i), _CHUNK):
        ci, cj = i[start : start + _CHUNK], j[start : start + _CHUNK]
        overlap = np.all((lo[ci] <= hi[cj]) & (lo[cj] <= hi[ci]), axis=1)
        ci, cj = ci[overlap], cj[overlap]
        hit = _triangles_cross(corners[ci], corners[cj])
        fa, fb = face_of[ci[hit]], face_of[cj[hit]]
        found.append(np.stack([np.minimum(fa, fb), np.maximum(fa, fb)], axis=1))
    out = np.concatenate(found) if found else np.zeros((0, 2), dtype=np.int64)
    out = out[out[:, 0] != out[:, 1]]  # a quad's own two triangles share an edge: never tested
    return np.unique(out, axis=0) if len(out) else out.reshape(0, 2)


def frames_with_crossings(results) -> dict[int, int]:
    """{step: number of crossing face pairs} for every output frame of a run that has any.

    results: a hycloth.Results (hycloth.open) of a run; its positions and display faces are in
    input order.
    """
    faces = results.mesh.faces
    pairs = candidate_pairs(triangles(faces)[0])
    out = {}
    for step in results.steps:
        n = len(crossings(results.positions(step), faces, pairs))
        if n:
            out[int(step)] = n
    return out
