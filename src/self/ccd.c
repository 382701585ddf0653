/* Continuous collision kernels (ccd.h). The four points are coplanar where the cubic
   g(t) = (A(t) x B(t)) . C(t) vanishes (VF: A = b - a, B = c - a, C = p - a; EE: A = p1 - p0,
   B = q1 - q0, C = p0 - q0, so that for both g > 0 when r lies on the side A x B points to). The
   CCD tests the distance at g's roots in [0, 1], in order, at the starts of its monotone pieces
   where the pair is within eta of the plane (a double root shows no sign change), and at t = 1. A
   pair that stays coplanar, or whose edges stay parallel (g ~ 0 throughout, its roots noise), is
   also sampled in time densely enough that a crossing cannot fall between two samples.

   Tolerances are relative to the pair's size (its largest extent over the step), with a floor at
   the rounding of its coordinates (a pair 1 m from the origin cannot resolve 1e-16 m). */
#include "ccd.h"

typedef enum {
  KIND_VF,
  KIND_EE
} Kind;

#define REL_TINY     1e-9  /* a distance below this fraction of the size has no direction of its own (the kernels lose ~eps / sin) */
#define REL_FLAT     1e-8  /* |A x B| below this fraction of |A| |B|: no plane (a sliver triangle, parallel edges) */
#define REL_STILL    1e-12 /* relative motion below this fraction of the size: the pair does not move */
#define REL_COPLANAR 1e-10 /* every coefficient of g below this fraction of the bound on its terms: g ~ 0 */
#define ROUND        (64 * PETSC_MACHINE_EPSILON)
#define MIN_SAMPLES  16
#define MAX_SAMPLES  1024
#define ROOT_WIDTH   1e-14 /* bisection stops at this width in t (the distance error is then ~1e-14 of the motion) */

static inline void Sub(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[0] - b[0];
  c[1] = a[1] - b[1];
  c[2] = a[2] - b[2];
}

static inline PetscReal Dot(const PetscReal a[3], const PetscReal b[3])
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline PetscReal Norm(const PetscReal a[3])
{
  return PetscSqrtReal(Dot(a, a));
}

static inline void Cross(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

static inline PetscReal Triple(const PetscReal a[3], const PetscReal b[3], const PetscReal c[3])
{
  PetscReal n[3];

  Cross(a, b, n);
  return Dot(n, c);
}

static inline PetscReal Clamp01(PetscReal s)
{
  return s < 0 ? 0 : (s > 1 ? 1 : s);
}

/* The parameter of the point of segment a + s e, s in [0, 1], closest to the point at offset q from a */
static inline PetscReal SegmentParameter(const PetscReal q[3], const PetscReal e[3])
{
  const PetscReal ee = Dot(e, e);

  return ee > 0 ? Clamp01(Dot(q, e) / ee) : 0;
}

/* Which points span A and B, and C, in g (first minus second) */
static const int Span[2][3][2] = {
  {{2, 1}, {3, 1}, {0, 1}},
  {{1, 0}, {3, 2}, {0, 2}}
};

/* A x B at x, unnormalized, and the scale its length is measured against (|A x B| = scale * sin) */
static void PlaneNormal(Kind kind, const PetscReal x[4][3], PetscReal N[3], PetscReal *scale)
{
  PetscReal A[3], B[3];

  Sub(x[Span[kind][0][0]], x[Span[kind][0][1]], A);
  Sub(x[Span[kind][1][0]], x[Span[kind][1][1]], B);
  Cross(A, B, N);
  if (kind == KIND_VF) { /* a triangle is flat when its area is small next to its longest edge squared */
    PetscReal C[3], l2;

    Sub(x[3], x[2], C);
    l2     = PetscMax(Dot(A, A), PetscMax(Dot(B, B), Dot(C, C)));
    *scale = l2;
  } else *scale = Norm(A) * Norm(B);
}

/* The closest point of the triangle x[1..3] to x[0] on one of its edges, for a triangle too flat for
   barycentric coordinates */
static PetscReal VFClosestOnEdges(const PetscReal x[4][3], PetscReal w[4], PetscReal r[3])
{
  static const int edge[3][2] = {
    {1, 2},
    {1, 3},
    {2, 3}
  };
  PetscReal best = PETSC_MAX_REAL;

  for (int e = 0; e < 3; e++) {
    const int i = edge[e][0], j = edge[e][1];
    PetscReal q[3], d[3], rr[3], s, d2;

    Sub(x[0], x[i], q);
    Sub(x[j], x[i], d);
    s = SegmentParameter(q, d);
    for (int k = 0; k < 3; k++) rr[k] = q[k] - s * d[k];
    d2 = Dot(rr, rr);
    if (d2 < best) {
      best = d2;
      w[0] = 1, w[1] = w[2] = w[3] = 0;
      w[i] = -(1 - s), w[j] = -s;
      for (int k = 0; k < 3; k++) r[k] = rr[k];
    }
  }
  return PetscSqrtReal(best);
}

/* Point-triangle closest point by the triangle's Voronoi regions (vertices, edges, face) */
static PetscReal VFClosest(const PetscReal x[4][3], PetscReal w[4], PetscReal r[3])
{
  const PetscReal *p = x[0], *a = x[1], *b = x[2], *c = x[3];
  PetscReal ab[3], ac[3], ap[3], bp[3], cp[3], N[3], scale, d1, d2, d3, d4, d5, d6, va, vb, vc, b0, b1, b2; /* the closest point's barycentric coordinates */

  PlaneNormal(KIND_VF, x, N, &scale);
  if (Norm(N) <= REL_FLAT * scale) return VFClosestOnEdges(x, w, r);
  Sub(b, a, ab);
  Sub(c, a, ac);
  Sub(p, a, ap);
  Sub(p, b, bp);
  Sub(p, c, cp);
  d1 = Dot(ab, ap), d2 = Dot(ac, ap);
  d3 = Dot(ab, bp), d4 = Dot(ac, bp);
  d5 = Dot(ab, cp), d6 = Dot(ac, cp);
  vc = d1 * d4 - d3 * d2;
  vb = d5 * d2 - d1 * d6;
  va = d3 * d6 - d5 * d4;
  /* the vertices' regions, the edges' (ab, ac, bc), else the face. There the coordinates come from
     cross products with N, which lose ~eps / sin of a sliver's angle where the dot products above
     lose ~eps / sin^2 (the clamps only catch rounding) */
  if (d1 <= 0 && d2 <= 0) b0 = 1, b1 = 0, b2 = 0;
  else if (d3 >= 0 && d4 <= d3) b0 = 0, b1 = 1, b2 = 0;
  else if (d6 >= 0 && d5 <= d6) b0 = 0, b1 = 0, b2 = 1;
  else if (vc <= 0 && d1 >= 0 && d3 <= 0) b1 = d1 / (d1 - d3), b0 = 1 - b1, b2 = 0;
  else if (vb <= 0 && d2 >= 0 && d6 <= 0) b2 = d2 / (d2 - d6), b0 = 1 - b2, b1 = 0;
  else if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) b2 = (d4 - d3) / ((d4 - d3) + (d5 - d6)), b1 = 1 - b2, b0 = 0;
  else {
    PetscReal q[3], nn = Dot(N, N);

    Cross(ap, ac, q);
    b1 = PetscMax(Dot(q, N) / nn, 0);
    Cross(ab, ap, q);
    b2 = PetscMax(Dot(q, N) / nn, 0);
    if (b1 + b2 > 1) {
      const PetscReal s = b1 + b2;

      b1 /= s, b2 /= s;
    }
    b0 = 1 - b1 - b2;
  }
  w[0] = 1, w[1] = -b0, w[2] = -b1, w[3] = -b2;
  for (int k = 0; k < 3; k++) r[k] = ap[k] - b1 * ab[k] - b2 * ac[k];
  return Norm(r);
}

/* Segment-segment closest points: the best of the stationary point of |r(s, u)|^2, clamped to the
   unit square, and of the square's four sides (each a point against a segment). The sides need no
   special case for parallel or zero-length segments, and the stationary point is only tried when
   the segments are not parallel to rounding. */
static PetscReal EEClosest(const PetscReal x[4][3], PetscReal w[4], PetscReal r[3])
{
  PetscReal dp[3], dq[3], r0[3], q[3], a, b, e, cc, f, den, s[5], u[5], best = PETSC_MAX_REAL;
  int       n = 0;

  Sub(x[1], x[0], dp);
  Sub(x[3], x[2], dq);
  Sub(x[0], x[2], r0); /* r(s, u) = r0 + s dp - u dq */
  a = Dot(dp, dp), b = Dot(dp, dq), e = Dot(dq, dq), cc = Dot(dp, r0), f = Dot(dq, r0);
  den = a * e - b * b;
  if (den > ROUND * a * e) {
    /* s alone: nearly parallel, it is off by ~eps / sin^2 of the angle, but that only slides the
       pair along the lines' valley; u is then the best for that s and s the best for that u,
       each well conditioned (solving for u as for s would put the pair across the valley) */
    const PetscReal si = Clamp01((b * f - cc * e) / den), ui = Clamp01((b * si + f) / e);

    s[n] = Clamp01((b * ui - cc) / a), u[n++] = ui;
  }
  for (int side = 0; side < 2; side++) { /* s = 0, 1: the end x[side] against segment q */
    Sub(x[side], x[2], q);
    s[n] = side, u[n++] = SegmentParameter(q, dq);
  }
  for (int side = 0; side < 2; side++) { /* u = 0, 1: the end x[2 + side] against segment p */
    Sub(x[2 + side], x[0], q);
    s[n] = SegmentParameter(q, dp), u[n++] = side;
  }
  for (int i = 0; i < n; i++) {
    PetscReal rr[3], d2;

    for (int k = 0; k < 3; k++) rr[k] = r0[k] + s[i] * dp[k] - u[i] * dq[k];
    d2 = Dot(rr, rr);
    if (d2 < best) {
      best = d2;
      w[0] = 1 - s[i], w[1] = s[i], w[2] = -(1 - u[i]), w[3] = -u[i];
      for (int k = 0; k < 3; k++) r[k] = rr[k];
    }
  }
  return PetscSqrtReal(best);
}

static PetscReal Closest(Kind kind, const PetscReal x[4][3], PetscReal w[4], PetscReal r[3])
{
  return kind == KIND_VF ? VFClosest(x, w, r) : EEClosest(x, w, r);
}

/* Unit normal of a contact at x: r / d unless d is tiny, then the plane's normal, then (no plane)
   a direction across the longest edge: hint's part across it when it has one (the CCD passes the
   start's relative position), else any */
static void UnitNormal(Kind kind, const PetscReal x[4][3], const PetscReal r[3], PetscReal d, PetscReal tiny, const PetscReal hint[3], PetscReal n[3])
{
  PetscReal N[3], scale, len, e[3] = {0, 0, 0}, le = 0;

  if (d > tiny) {
    for (int k = 0; k < 3; k++) n[k] = r[k] / d;
    return;
  }
  PlaneNormal(kind, x, N, &scale);
  len = Norm(N);
  if (len > REL_FLAT * scale) {
    for (int k = 0; k < 3; k++) n[k] = N[k] / len;
    return;
  }
  for (int i = 0; i < 4; i++)
    for (int j = i + 1; j < 4; j++) {
      PetscReal ed[3], l;

      if (kind == KIND_VF ? i == 0 : !((i == 0 && j == 1) || (i == 2 && j == 3))) continue; /* the triangle's edges, or the two edges */
      Sub(x[j], x[i], ed);
      l = Norm(ed);
      if (l > le) {
        le = l;
        for (int k = 0; k < 3; k++) e[k] = ed[k];
      }
    }
  if (le > 0)
    for (int k = 0; k < 3; k++) e[k] /= le;
  if (hint) {
    const PetscReal he = Dot(hint, e);
    PetscReal       h[3], lh, lhint = Norm(hint);

    for (int k = 0; k < 3; k++) h[k] = hint[k] - he * e[k];
    lh = Norm(h);
    if (lh > 0 && lh > 1e-6 * lhint) {
      for (int k = 0; k < 3; k++) n[k] = h[k] / lh;
      return;
    }
  }
  if (le == 0) { /* all points coincide */
    n[0] = 0, n[1] = 0, n[2] = 1;
    return;
  }
  {
    /* across e: e cross the axis it is least along */
    int       m       = 0;
    PetscReal axis[3] = {0, 0, 0};

    for (int k = 1; k < 3; k++)
      if (PetscAbsReal(e[k]) < PetscAbsReal(e[m])) m = k;
    axis[m] = 1;
    Cross(e, axis, n);
    len = Norm(n);
    for (int k = 0; k < 3; k++) n[k] /= len;
  }
}

/* Largest distance from x[0] to the other points, and largest coordinate */
static void Extent(const PetscReal x[4][3], PetscReal *size, PetscReal *big)
{
  for (int k = 0; k < 4; k++) {
    PetscReal d[3];

    Sub(x[k], x[0], d);
    *size = PetscMax(*size, Norm(d));
    for (int i = 0; i < 3; i++) *big = PetscMax(*big, PetscAbsReal(x[k][i]));
  }
}

static PetscReal Distance(Kind kind, const PetscReal x[4][3], PetscReal w[4], PetscReal n[3])
{
  PetscReal r[3], d = Closest(kind, x, w, r), size = 0, big = 0;

  Extent(x, &size, &big);
  UnitNormal(kind, x, r, d, REL_TINY * size + ROUND * big, NULL, n);
  return d;
}

PetscReal ClothSelfVertexFaceDistance(const PetscReal x[4][3], PetscReal w[4], PetscReal n[3])
{
  return Distance(KIND_VF, x, w, n);
}

PetscReal ClothSelfEdgeEdgeDistance(const PetscReal x[4][3], PetscReal w[4], PetscReal n[3])
{
  return Distance(KIND_EE, x, w, n);
}

/* ---- the continuous test ---- */

typedef struct {
  Kind kind;
  const PetscReal (*x0)[3], (*x1)[3];
  PetscReal dx[4][3];
  PetscReal eta, tiny, still, round; /* lengths: no direction below tiny, no motion below still, rounding of a relative position */
  PetscReal c[4];                    /* g(t) = c0 + c1 t + c2 t^2 + c3 t^3 */
  PetscReal A[3], B[3], dA[3], dB[3];
  PetscReal ground; /* g's rounding */
} Motion;

static inline PetscReal G(const Motion *m, PetscReal t)
{
  return ((m->c[3] * t + m->c[2]) * t + m->c[1]) * t + m->c[0];
}

static inline PetscReal DG(const Motion *m, PetscReal t)
{
  return (3 * m->c[3] * t + 2 * m->c[2]) * t + m->c[1];
}

/* |A(t) x B(t)|: g / |A x B| is the distance to the plane (VF) or between the edges' lines (EE) */
static PetscReal PlaneNorm(const Motion *m, PetscReal t)
{
  PetscReal A[3], B[3], N[3];

  for (int k = 0; k < 3; k++) A[k] = m->A[k] + t * m->dA[k], B[k] = m->B[k] + t * m->dB[k];
  Cross(A, B, N);
  return Norm(N);
}

/* The contact at t, if the pair is within eta there and approaching. At a root of g, dt is how far
   off the true coplanar instant t may be: r is then only known to |v| dt and, below that, has no
   direction of its own (it would point along the motion, not across the plane). */
static PetscBool Try(const Motion *m, PetscReal t, PetscReal dt, ClothSelfContact *c)
{
  PetscReal xt[4][3], w[4], r[3], r0[3] = {0, 0, 0}, v[3] = {0, 0, 0}, n[3], d, s;

  for (int k = 0; k < 4; k++)
    for (int i = 0; i < 3; i++) xt[k][i] = t == 1 ? m->x1[k][i] : m->x0[k][i] + t * m->dx[k][i];
  d = Closest(m->kind, xt, w, r);
  if (!(d < m->eta)) return PETSC_FALSE;
  /* the relative position at the start and the relative motion, with the contact's weights (their
     sum is 0, so measuring from point 0 leaves them unchanged and keeps the translation out) */
  for (int k = 1; k < 4; k++)
    for (int i = 0; i < 3; i++) {
      r0[i] += w[k] * (m->x0[k][i] - m->x0[0][i]);
      v[i] += w[k] * (m->dx[k][i] - m->dx[0][i]);
    }
  UnitNormal(m->kind, xt, r, d, PetscMax(m->tiny, Norm(v) * dt), r0, n);
  s = Dot(n, r0);
  if (PetscAbsReal(s) > m->round) { /* the side the pair came from */
    if (s < 0)
      for (int k = 0; k < 3; k++) n[k] = -n[k];
  } else { /* r0 ~0 or across n: the side of the plane g(0) says, when n is along the plane's normal */
    PetscReal N[3], scale, len, nN = 0;

    PlaneNormal(m->kind, xt, N, &scale);
    len = Norm(N);
    if (len > REL_FLAT * scale) nN = Dot(n, N) / len;
    if (PetscAbsReal(m->c[0]) > m->ground && PetscAbsReal(nN) > 0.5) {
      if (m->c[0] * nN < 0)
        for (int k = 0; k < 3; k++) n[k] = -n[k];
    } else if (Dot(n, v) > 0) /* no side to go by: take it as approaching, a false positive only costs an impulse */
      for (int k = 0; k < 3; k++) n[k] = -n[k];
  }
  if (!(Dot(n, v) < -m->still)) return PETSC_FALSE;
  if (c) {
    c->t = t;
    c->d = d;
    for (int k = 0; k < 4; k++) c->w[k] = w[k];
    for (int k = 0; k < 3; k++) c->n[k] = n[k];
  }
  return PETSC_TRUE;
}

/* Roots of g' = c1 + 2 c2 t + 3 c3 t^2 strictly inside (0, 1), increasing; the stable quadratic
   formula keeps the small root accurate when c3 is tiny (the other then falls far outside) */
static int DerivativeRoots(const PetscReal c[4], PetscReal t[2])
{
  const PetscReal qa = 3 * c[3], qb = 2 * c[2], qc = c[1];
  PetscReal       r[2], disc, q;
  int             n = 0, m = 0;

  if (qa == 0) {
    if (qb != 0) r[n++] = -qc / qb;
  } else {
    disc = qb * qb - 4 * qa * qc;
    if (disc < 0 && disc >= -1e-12 * (qb * qb + PetscAbsReal(4 * qa * qc))) disc = 0; /* a double root lost to rounding */
    if (disc >= 0) {
      q = -0.5 * (qb + (qb < 0 ? -1 : 1) * PetscSqrtReal(disc));
      if (q != 0) {
        r[n++] = q / qa;
        r[n++] = qc / q;
      } else r[n++] = 0;
    }
  }
  for (int i = 0; i < n; i++)
    if (r[i] > 0 && r[i] < 1) t[m++] = r[i];
  if (m == 2 && t[1] < t[0]) {
    const PetscReal s = t[0];

    t[0] = t[1], t[1] = s;
  }
  return m;
}

/* The root of g in [lo, hi], where g(lo) = glo and g(hi) have opposite signs, by bisection */
static PetscReal Bisect(const Motion *m, PetscReal lo, PetscReal hi, PetscReal glo)
{
  for (int it = 0; it < 64 && hi - lo > ROOT_WIDTH; it++) {
    const PetscReal mid = 0.5 * (lo + hi), gm = G(m, mid);

    if (gm == 0) return mid;
    if ((gm < 0) == (glo < 0)) lo = mid, glo = gm;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

typedef struct {
  PetscReal t, dt; /* the instant, and (roots) its uncertainty */
} Candidate;

/* The instants the cubic points to, increasing: its roots in [0, 1], and the starts of its monotone
   pieces (t = 0 and g's extrema) where the pair is within eta of the plane: a double root hides
   there without a sign change */
static int RootCandidates(const Motion *m, Candidate cand[6])
{
  PetscReal split[4];
  int       nsplit = 0, n = 0;

  split[nsplit++] = 0;
  nsplit += DerivativeRoots(m->c, &split[1]);
  split[nsplit++] = 1;
  for (int i = 0; i + 1 < nsplit; i++) {
    const PetscReal lo = split[i], hi = split[i + 1], glo = G(m, lo), ghi = G(m, hi);

    if (PetscAbsReal(glo) <= m->eta * PlaneNorm(m, lo) + m->ground) cand[n].t = lo, cand[n++].dt = 0;
    if (glo != 0 && ghi != 0 && (glo < 0) != (ghi < 0)) {
      const PetscReal t = Bisect(m, lo, hi, glo), slope = PetscAbsReal(DG(m, t));

      cand[n].t = t, cand[n++].dt = ROOT_WIDTH + (slope > 0 ? PetscMin(m->ground / slope, 1) : 1);
    }
  }
  return n;
}

static PetscBool CCD(Kind kind, const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal eta, ClothSelfContact *c)
{
  Motion    m;
  Candidate cand[6];
  PetscReal size = 0, big = 0, motion = 0, C[3], dC[3], cmax = 0, gscale;
  int       ncand, next = 0;

  m.kind = kind, m.x0 = x0, m.x1 = x1, m.eta = eta;
  for (int k = 0; k < 4; k++) Sub(x1[k], x0[k], m.dx[k]);
  Extent(x0, &size, &big);
  Extent(x1, &size, &big);
  for (int k = 1; k < 4; k++) {
    PetscReal d[3];

    Sub(m.dx[k], m.dx[0], d);
    motion = PetscMax(motion, Norm(d));
  }
  m.tiny  = REL_TINY * size + ROUND * big;
  m.still = REL_STILL * size + ROUND * big;
  m.round = ROUND * size;
  /* a pair that does not move relative to itself cannot come to cross (the caller's loop stops on it) */
  if (!(eta > 0) || motion <= m.still) return PETSC_FALSE;

  Sub(x0[Span[kind][0][0]], x0[Span[kind][0][1]], m.A);
  Sub(x0[Span[kind][1][0]], x0[Span[kind][1][1]], m.B);
  Sub(x0[Span[kind][2][0]], x0[Span[kind][2][1]], C);
  Sub(m.dx[Span[kind][0][0]], m.dx[Span[kind][0][1]], m.dA);
  Sub(m.dx[Span[kind][1][0]], m.dx[Span[kind][1][1]], m.dB);
  Sub(m.dx[Span[kind][2][0]], m.dx[Span[kind][2][1]], dC);
  m.c[0]   = Triple(m.A, m.B, C);
  m.c[1]   = Triple(m.dA, m.B, C) + Triple(m.A, m.dB, C) + Triple(m.A, m.B, dC);
  m.c[2]   = Triple(m.dA, m.dB, C) + Triple(m.dA, m.B, dC) + Triple(m.A, m.dB, dC);
  m.c[3]   = Triple(m.dA, m.dB, dC);
  gscale   = (Norm(m.A) + Norm(m.dA)) * (Norm(m.B) + Norm(m.dB)) * (Norm(C) + Norm(dC));
  m.ground = ROUND * gscale;
  for (int i = 0; i < 4; i++) cmax = PetscMax(cmax, PetscAbsReal(m.c[i]));
  ncand = RootCandidates(&m, cand);

  if (cmax <= REL_COPLANAR * gscale) {
    /* g ~ 0 throughout (coplanar, parallel edges, or nearly): its roots may be noise. Samples too,
       in time order with them: the distance changes at most 2 motion per unit t (sum |w| = 2), so
       samples 1 / n apart with n >= 2 motion / eta see a crossing within eta / 2. A sample in
       contact after one that is not is moved back, by bisection, to near where the contact begins. */
    const PetscReal want = PetscCeilReal(2 * motion / eta);
    const int       n    = want > MAX_SAMPLES ? MAX_SAMPLES : (want < MIN_SAMPLES ? MIN_SAMPLES : (int)want);

    for (int j = 0; j <= n; j++) {
      const PetscReal t = j == n ? 1 : (PetscReal)j / n;

      for (; next < ncand && cand[next].t <= t; next++)
        if (Try(&m, cand[next].t, cand[next].dt, c)) return PETSC_TRUE;
      if (Try(&m, t, 0, c)) {
        PetscReal lo = (PetscReal)(j - 1) / n, hi = t;

        for (int it = 0; j > 0 && it < 30; it++) {
          const PetscReal mid = 0.5 * (lo + hi);

          if (Try(&m, mid, 0, c)) hi = mid;
          else lo = mid;
        }
        if (hi != t) Try(&m, hi, 0, c);
        return PETSC_TRUE;
      }
    }
    return PETSC_FALSE;
  }
  for (int i = 0; i < ncand; i++)
    if (Try(&m, cand[i].t, cand[i].dt, c)) return PETSC_TRUE;
  /* a pair that ends inside the margin, still approaching, with no coplanar instant seen */
  return Try(&m, 1, 0, c);
}

PetscBool ClothSelfVertexFaceCCD(const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal eta, ClothSelfContact *c)
{
  return CCD(KIND_VF, x0, x1, eta, c);
}

PetscBool ClothSelfEdgeEdgeCCD(const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal eta, ClothSelfContact *c)
{
  return CCD(KIND_EE, x0, x1, eta, c);
}
