"""hycloth.intersections, the exact check of crossing faces: hand-made triangle pairs of every
kind (crossing, touching, parallel, coplanar overlapping, disjoint, sharing a vertex or an edge),
and random triangles against an independent slow implementation in exact rational arithmetic."""
from fractions import Fraction

import numpy as np
import pytest

from hycloth.intersections import crossings, triangles

A = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]


def pair(b):
    """Triangle A (particles 0-2) and b (particles 3-5), as positions and faces."""
    return np.array(A + list(b), dtype=float), np.array([[0, 1, 2], [3, 4, 5]])


def found(b):
    x, faces = pair(b)
    return len(crossings(x, faces))


def test_an_edge_through_the_other_triangle_crosses():
    assert found([(0.2, 0.2, -1), (0.3, 0.2, 1), (0.2, 0.4, 1)]) == 1
    # and with the roles swapped
    x, faces = pair([(0.2, 0.2, -1), (0.3, 0.2, 1), (0.2, 0.4, 1)])
    assert crossings(x, faces[::-1]).tolist() == [[0, 1]]


def test_two_triangles_crossing_without_a_vertex_inside_either_cross():
    # a long thin triangle through A's middle, its vertices all outside A's outline
    assert found([(-1, 0.3, -0.5), (2, 0.3, -0.5), (0.3, 0.3, 2)]) == 1


@pytest.mark.parametrize("b", [
    [(0.2, 0.2, 0), (0.2, 0.3, 1), (0.5, 0.2, 1)],    # a vertex on A's inside
    [(0.1, 0.1, 0), (0.4, 0.1, 0), (0.2, 0.2, 1)],    # an edge lying in A's plane, inside it
    [(0.5, 0.5, -1), (0.5, 0.5, 1), (2, 2, 0)],       # an edge through A's hypotenuse
    [(0, 0, 0.0), (-1, 0, 1), (0, -1, 1)],            # a vertex on A's corner (not shared by index)
], ids=["vertex-inside", "edge-in-plane", "through-boundary", "corner"])
def test_touching_is_not_crossing(b):
    assert found(b) == 0


def test_parallel_disjoint_and_coplanar_overlapping_do_not_cross():
    assert found([(x, y, 0.5) for x, y, _ in A]) == 0                  # parallel
    assert found([(x + 5, y, z) for x, y, z in A]) == 0                # disjoint
    assert found([(0.2, 0.2, 0), (1.2, 0.2, 0), (0.2, 1.2, 0)]) == 0   # coplanar, overlapping: touching by the convention


def test_faces_sharing_a_vertex_or_an_edge_are_not_tested():
    # b pierces A, but shares particle 0 (then the edge 0-1) with it
    x = np.array(A + [(0.3, 0.2, -1), (0.2, 0.3, 1), (0.3, 0.3, 1)], dtype=float)
    assert len(crossings(x, [[0, 1, 2], [3, 4, 5]])) == 1
    assert len(crossings(x, [[0, 1, 2], [0, 4, 5]])) == 0
    assert len(crossings(x, [[0, 1, 2], [0, 1, 4]])) == 0


def test_quads_are_split_and_reported_by_face():
    # quad 0 in the plane z = 0, quad 1 a vertical quad through its middle
    x = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
                  (0.5, -1, -1), (0.5, 2, -1), (0.5, 2, 1), (0.5, -1, 1)], dtype=float)
    assert crossings(x, [[0, 1, 2, 3], [4, 5, 6, 7]]).tolist() == [[0, 1]]
    tris, face = triangles(np.array([[0, 1, 2, 3], [4, 5, 6, -1]]))
    assert tris.tolist() == [[0, 1, 2], [4, 5, 6], [0, 2, 3]] and face.tolist() == [0, 1, 0]


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="faces must be"):
        crossings(np.zeros((3, 3)), [0, 1, 2])
    with pytest.raises(ValueError, match="outside"):
        crossings(np.zeros((3, 3)), [[0, 1, 3]])


def slow_crossings(x, faces):
    """Every pair of triangles sharing no vertex, an edge of one cut with the other's plane in
    exact rationals and the cut point tested strictly inside the other (a different test from
    the module's orientation signs)."""
    X = [[Fraction(float(c)) for c in p] for p in x]

    def sub(u, v):
        return [u[k] - v[k] for k in range(3)]

    def cross(u, v):
        return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]

    def dot(u, v):
        return sum(u[k] * v[k] for k in range(3))

    def edge_through(p, q, a, b, c):
        n = cross(sub(b, a), sub(c, a))
        dp, dq = dot(n, sub(p, a)), dot(n, sub(q, a))
        if dp * dq >= 0:
            return False
        t = dp / (dp - dq)
        point = [p[k] + t * (q[k] - p[k]) for k in range(3)]
        return all(dot(n, cross(sub(v, u), sub(point, u))) > 0 for u, v in ((a, b), (b, c), (c, a)))

    out = set()
    for i in range(len(faces)):
        for j in range(i + 1, len(faces)):
            if set(faces[i]) & set(faces[j]):
                continue
            ti, tj = [X[k] for k in faces[i]], [X[k] for k in faces[j]]
            if any(edge_through(s[e], s[(e + 1) % 3], *o) for s, o in ((ti, tj), (tj, ti)) for e in range(3)):
                out.add((i, j))
    return out


@pytest.mark.parametrize("seed", range(4))
def test_random_triangles_agree_with_the_slow_exact_check(seed):
    rng = np.random.default_rng(seed)
    # separate triangles, and a mesh of triangles sharing vertices
    centres = rng.uniform(0, 1, (50, 1, 3))
    x1 = (centres + rng.uniform(-0.2, 0.2, (50, 3, 3))).reshape(-1, 3)
    f1 = np.arange(150).reshape(50, 3)
    x2 = rng.uniform(0, 1, (30, 3))
    f2 = np.array([rng.choice(30, 3, replace=False) for _ in range(60)])
    for x, faces in ((x1, f1), (x2, f2)):
        fast = {tuple(p) for p in crossings(x, faces).tolist()}
        slow = slow_crossings(x, faces.tolist())
        assert fast == slow
        assert len(slow) >= 3  # the random sets do cross: the comparison means something
