static char help[] = "The self-collision kernels (src/self/ccd.c): closest distances against independent computations, every constructed crossing\n"
                     "found at its time with the normal on the side the pair came from, and no contact for separated, still or separating pairs.\n"
                     "  -seed <n>: other random cases than the fixed ones (0)\n";
/* Every rank runs the same cases (the kernels are serial): the test only checks that they behave
   the same at 1 and 2 ranks. Scales are the cloth's: pairs ~1e-2 m across, up to ~1 m from the
   origin, steps moving them 1e-7 .. 1e-2 m, margins eta 1e-4 .. 1e-3 m. */
#include "../src/self/ccd.h"

/* ---- a small LCG (Knuth's MMIX constants), so every run draws the same cases ---- */
static unsigned long long state = 0x5eed2024ULL;

static PetscReal Rand(void)
{
  state = state * 6364136223846793005ULL + 1442695040888963407ULL;
  return (PetscReal)(state >> 11) * (1.0 / 9007199254740992.0); /* [0, 1) */
}

static PetscReal Uniform(PetscReal lo, PetscReal hi)
{
  return lo + (hi - lo) * Rand();
}

static PetscReal LogUniform(PetscReal lo, PetscReal hi)
{
  return lo * PetscPowReal(hi / lo, Rand());
}

static PetscReal Sign(void)
{
  return Rand() < 0.5 ? -1 : 1;
}

/* ---- small vector helpers ---- */
static PetscReal Dot(const PetscReal a[3], const PetscReal b[3])
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static PetscReal Norm(const PetscReal a[3])
{
  return PetscSqrtReal(Dot(a, a));
}

static void Cross(const PetscReal a[3], const PetscReal b[3], PetscReal c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

static void Axpy(PetscReal s, const PetscReal x[3], PetscReal y[3])
{
  for (int k = 0; k < 3; k++) y[k] += s * x[k];
}

static void Normalize(PetscReal a[3])
{
  const PetscReal l = Norm(a);

  for (int k = 0; k < 3; k++) a[k] /= l;
}

/* components uniform in [-s, s] */
static void RandVec(PetscReal s, PetscReal v[3])
{
  for (int k = 0; k < 3; k++) v[k] = Uniform(-s, s);
}

static void RandDir(PetscReal d[3])
{
  do RandVec(1, d);
  while (Norm(d) < 0.1 || Norm(d) > 1);
  Normalize(d);
}

/* a unit vector across d */
static void Across(const PetscReal d[3], PetscReal e[3])
{
  PetscReal r[3], u[3] = {d[0], d[1], d[2]};

  Normalize(u);
  do {
    RandDir(r);
    Cross(u, r, e);
  } while (Norm(e) < 0.1);
  Normalize(e);
}

/* a centre: anywhere from near the origin to ~1 m from it (the coordinates' rounding grows with it) */
static void RandCentre(PetscReal c[3])
{
  const PetscReal r = LogUniform(1e-3, 1);

  RandVec(r, c);
}

static PetscReal Big(const PetscReal x0[4][3], const PetscReal x1[4][3])
{
  PetscReal b = 0;

  for (int k = 0; k < 4; k++)
    for (int i = 0; i < 3; i++) b = PetscMax(b, PetscMax(PetscAbsReal(x0[k][i]), PetscAbsReal(x1[k][i])));
  return b;
}

static void At(const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal t, PetscReal x[4][3])
{
  for (int k = 0; k < 4; k++)
    for (int i = 0; i < 3; i++) x[k][i] = x0[k][i] + t * (x1[k][i] - x0[k][i]);
}

/* the pair's largest extent from point 0, and its largest relative motion */
static void Scales(const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal *size, PetscReal *motion)
{
  PetscReal e[3];

  *size = *motion = 0;
  for (int k = 1; k < 4; k++) {
    for (int j = 0; j < 3; j++) e[j] = x0[k][j] - x0[0][j];
    *size = PetscMax(*size, Norm(e));
    for (int j = 0; j < 3; j++) e[j] = x1[k][j] - x1[0][j];
    *size = PetscMax(*size, Norm(e));
    for (int j = 0; j < 3; j++) e[j] = (x1[k][j] - x0[k][j]) - (x1[0][j] - x0[0][j]);
    *motion = PetscMax(*motion, Norm(e));
  }
}

/* how far two computations of a distance may differ: a little above the coordinates' rounding */
static PetscReal Slack(const PetscReal x0[4][3], const PetscReal x1[4][3])
{
  PetscReal size, motion;

  Scales(x0, x1, &size, &motion);
  return 1e-12 * size + 100 * PETSC_MACHINE_EPSILON * Big(x0, x1);
}

/* sum w x, measured from point 0 (the weights sum to 0) */
static void Combine(const PetscReal w[4], const PetscReal x[4][3], PetscReal r[3])
{
  for (int i = 0; i < 3; i++) {
    r[i] = 0;
    for (int k = 1; k < 4; k++) r[i] += w[k] * (x[k][i] - x[0][i]);
  }
}

/* ---- independent references ---- */

/* point p to segment ab, by clamped projection */
static PetscReal RefPointSegment(const PetscReal p[3], const PetscReal a[3], const PetscReal b[3])
{
  PetscReal ab[3], ap[3], s, ee, d[3];

  for (int k = 0; k < 3; k++) ab[k] = b[k] - a[k], ap[k] = p[k] - a[k];
  ee = Dot(ab, ab);
  s  = ee > 0 ? Dot(ap, ab) / ee : 0;
  s  = PetscMax(0, PetscMin(1, s));
  for (int k = 0; k < 3; k++) d[k] = ap[k] - s * ab[k];
  return Norm(d);
}

/* point to triangle: the projection on the plane when it falls inside (its coordinates from the
   areas of the triangles it makes with the edges, by cross products with the normal), else the
   closest of the three edges (also for a flat triangle) */
static PetscReal RefPointTriangle(const PetscReal p[3], const PetscReal a[3], const PetscReal b[3], const PetscReal c[3])
{
  PetscReal ab[3], ac[3], ap[3], N[3], q[3], nn, e;

  for (int k = 0; k < 3; k++) ab[k] = b[k] - a[k], ac[k] = c[k] - a[k], ap[k] = p[k] - a[k];
  Cross(ab, ac, N);
  nn = Dot(N, N);
  e  = PetscMin(RefPointSegment(p, a, b), PetscMin(RefPointSegment(p, a, c), RefPointSegment(p, b, c)));
  if (nn > 1e-16 * Dot(ab, ab) * Dot(ac, ac)) {
    PetscReal u, v;

    Cross(ap, ac, q);
    u = Dot(q, N) / nn;
    Cross(ab, ap, q);
    v = Dot(q, N) / nn;
    if (u >= 0 && v >= 0 && u + v <= 1) return PetscMin(PetscAbsReal(Dot(N, ap)) / PetscSqrtReal(nn), e);
  }
  return e;
}

/* segment to segment: golden-section search over the first segment's parameter of the (convex)
   distance from its point to the second segment */
static PetscReal RefSegmentSegment(const PetscReal p0[3], const PetscReal p1[3], const PetscReal q0[3], const PetscReal q1[3])
{
  const PetscReal g  = 0.5 * (PetscSqrtReal(5.0) - 1);
  PetscReal       lo = 0, hi = 1, best, s1, s2, f1, f2, x[3];

#define AT(s, f) \
  do { \
    for (int k = 0; k < 3; k++) x[k] = p0[k] + (s) * (p1[k] - p0[k]); \
    f = RefPointSegment(x, q0, q1); \
  } while (0)
  AT(0.0, f1);
  AT(1.0, f2);
  best = PetscMin(f1, f2);
  s1 = hi - g * (hi - lo), s2 = lo + g * (hi - lo);
  AT(s1, f1);
  AT(s2, f2);
  for (int it = 0; it < 90; it++) {
    if (f1 < f2) {
      hi = s2, s2 = s1, f2 = f1;
      s1 = hi - g * (hi - lo);
      AT(s1, f1);
    } else {
      lo = s1, s1 = s2, f1 = f2;
      s2 = lo + g * (hi - lo);
      AT(s2, f2);
    }
    best = PetscMin(best, PetscMin(f1, f2));
  }
#undef AT
  return best;
}

static PetscReal RefDistance(PetscBool vf, const PetscReal x[4][3])
{
  return vf ? RefPointTriangle(x[0], x[1], x[2], x[3]) : RefSegmentSegment(x[0], x[1], x[2], x[3]);
}

/* ---- 1. distance kernels ---- */

/* What the kernel returned is self-consistent (w of the right form, r = sum w x of length d, n unit
   and along r when d is not tiny) and d matches the reference to tol */
static PetscErrorCode CheckDistance(PetscBool vf, const PetscReal x[4][3], PetscReal tol, const char what[], PetscInt i)
{
  PetscReal w[4], n[3], r[3], d, ref, size = 0;

  PetscFunctionBegin;
  d   = vf ? ClothSelfVertexFaceDistance(x, w, n) : ClothSelfEdgeEdgeDistance(x, w, n);
  ref = RefDistance(vf, x);
  for (int k = 1; k < 4; k++) {
    PetscReal e[3];

    for (int j = 0; j < 3; j++) e[j] = x[k][j] - x[0][j];
    size = PetscMax(size, Norm(e));
  }
  PetscCheck(PetscAbsReal(d - ref) <= tol, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": distance %.17g, reference %.17g (difference %g > %g)", what,
             i, (double)d, (double)ref, (double)PetscAbsReal(d - ref), (double)tol);
  Combine(w, x, r);
  PetscCheck(PetscAbsReal(Norm(r) - d) <= 1e-12 * size + 1e-15, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": |sum w x| = %g but d = %g", what, i,
             (double)Norm(r), (double)d);
  if (vf) {
    PetscCheck(w[0] == 1 && w[1] <= 0 && w[2] <= 0 && w[3] <= 0 && PetscAbsReal(w[1] + w[2] + w[3] + 1) < 1e-12, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "%s %" PetscInt_FMT ": weights %g %g %g %g are not (1, -barycentric)", what, i, (double)w[0], (double)w[1], (double)w[2], (double)w[3]);
  } else {
    PetscCheck(w[0] >= 0 && w[1] >= 0 && w[2] <= 0 && w[3] <= 0 && PetscAbsReal(w[0] + w[1] - 1) < 1e-12 && PetscAbsReal(w[2] + w[3] + 1) < 1e-12,
               PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": weights %g %g %g %g are not (1 - s, s, -(1 - u), -u)", what, i, (double)w[0],
               (double)w[1], (double)w[2], (double)w[3]);
  }
  PetscCheck(PetscAbsReal(Norm(n) - 1) < 1e-12, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": |n| = %.17g", what, i, (double)Norm(n));
  if (d > 1e-6 * size)
    PetscCheck(Dot(n, r) > (1 - 1e-9) * d, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": n . r = %g, not |r| = %g", what, i, (double)Dot(n, r),
               (double)d);
  PetscFunctionReturn(0);
}

static PetscErrorCode TestDistances(PetscInt counts[2])
{
  PetscReal x[4][3], c[3], L, e[3], t[3];

  PetscFunctionBegin;
  /* random triangles and points around them */
  for (PetscInt i = 0; i < 4000; i++) {
    RandCentre(c);
    L = LogUniform(1e-3, 3e-2);
    for (int k = 0; k < 4; k++) {
      RandVec(k ? L : 2 * L, x[k]);
      Axpy(1, c, x[k]);
    }
    PetscCall(CheckDistance(PETSC_TRUE, x, 1e-12 * L + 1e-14, "random VF", i));
    counts[0]++;
  }
  /* against a dense sampling of the triangle: nothing sampled is closer, and the samples come within their spacing */
  for (PetscInt i = 0; i < 200; i++) {
    const int M = 60;
    PetscReal w[4], n[3], d, best = PETSC_MAX_REAL, emax = 0;

    RandCentre(c);
    L = LogUniform(1e-3, 3e-2);
    for (int k = 0; k < 4; k++) {
      RandVec(k ? L : 2 * L, x[k]);
      Axpy(1, c, x[k]);
    }
    d = ClothSelfVertexFaceDistance(x, w, n);
    for (int a = 0; a <= M; a++)
      for (int b = 0; a + b <= M; b++) {
        PetscReal q[3];

        for (int k = 0; k < 3; k++) q[k] = x[0][k] - (x[1][k] + a * (x[2][k] - x[1][k]) / M + b * (x[3][k] - x[1][k]) / M);
        best = PetscMin(best, Norm(q));
      }
    for (int k = 1; k < 4; k++)
      for (int j = k + 1; j < 4; j++) {
        for (int m = 0; m < 3; m++) e[m] = x[j][m] - x[k][m];
        emax = PetscMax(emax, Norm(e));
      }
    PetscCheck(d <= best + 1e-14 && best <= d + emax / M, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "sampled VF %" PetscInt_FMT ": distance %g, samples' closest %g (spacing %g)", i, (double)d, (double)best, (double)(emax / M));
    counts[0]++;
  }
  /* flat triangles: collinear corners (exactly or to 1e-12 or 1e-10 of their size, below the
     kernel's 1e-8), two corners or all three the same */
  for (PetscInt i = 0; i < 1000; i++) {
    const int kind = (int)(i % 5);

    RandCentre(c);
    L = LogUniform(1e-3, 3e-2);
    RandVec(2 * L, x[0]);
    RandVec(L, x[1]);
    RandVec(L, x[2]);
    Axpy(1, c, x[0]);
    Axpy(1, c, x[1]);
    Axpy(1, c, x[2]);
    for (int k = 0; k < 3; k++) e[k] = x[2][k] - x[1][k];
    Across(e, t);
    {
      const PetscReal lam = Uniform(-1.5, 2.5), off = kind == 0 ? 0 : (kind == 1 ? 1e-12 : 1e-10) * Norm(e);

      for (int k = 0; k < 3; k++) x[3][k] = x[1][k] + lam * e[k] + off * t[k];
    }
    if (kind == 3)
      for (int k = 0; k < 3; k++) x[2][k] = x[1][k];
    if (kind == 4)
      for (int k = 0; k < 3; k++) x[2][k] = x[3][k] = x[1][k];
    PetscCall(CheckDistance(PETSC_TRUE, x, 2e-8 * 4 * L + 1e-14, "flat VF", i));
    counts[0]++;
  }
  /* random segment pairs */
  for (PetscInt i = 0; i < 4000; i++) {
    RandCentre(c);
    L = LogUniform(1e-3, 3e-2);
    for (int k = 0; k < 4; k++) {
      RandVec(L, x[k]);
      Axpy(1, c, x[k]);
    }
    PetscCall(CheckDistance(PETSC_FALSE, x, 1e-12 * L + 1e-14, "random EE", i));
    counts[1]++;
  }
  /* parallel (or antiparallel, or to 1e-9 rad) segments, overlapping or not, collinear ones, points, and
     nearly parallel (1e-8 .. 1e-2 rad) ones that meet or nearly */
  for (PetscInt i = 0; i < 2000; i++) {
    const int kind = (int)(i % 6);
    PetscReal dir[3], off[3], lp, lq, s0, ang;

    RandCentre(c);
    L = LogUniform(1e-3, 3e-2);
    RandDir(dir);
    Across(dir, off);
    lp = Uniform(0.1, 1) * L, lq = Sign() * Uniform(0.1, 1) * L, s0 = Uniform(-1.5, 1.5) * L;
    ang = kind == 2 ? 1e-9 : (kind == 5 ? LogUniform(1e-8, 1e-2) : 0);
    for (int k = 0; k < 3; k++) {
      const PetscReal h = kind == 1 || kind == 5 ? 0 : Uniform(0, 1) * L; /* kind 1: collinear; 5: nearly parallel, from a point on the first's line */

      x[0][k] = c[k];
      x[1][k] = c[k] + lp * dir[k];
      x[2][k] = c[k] + s0 * dir[k] + h * off[k];
      x[3][k] = x[2][k] + lq * (dir[k] + ang * off[k]);
    }
    if (kind == 3)
      for (int k = 0; k < 3; k++) x[1][k] = x[0][k]; /* a point against a segment */
    if (kind == 4)
      for (int k = 0; k < 3; k++) x[1][k] = x[0][k], x[3][k] = x[2][k]; /* two points */
    PetscCall(CheckDistance(PETSC_FALSE, x, 1e-11 * L + 1e-14, "parallel EE", i));
    counts[1]++;
  }
  PetscFunctionReturn(0);
}

/* ---- 2 and 4. constructed crossings ---- */

typedef struct {
  PetscInt  n, early, at0, redrawn;
  PetscReal worst_dt;    /* the largest t - t* of the ones after t*, over its allowance */
  PetscReal worst_early; /* the largest (t* - t) vn / eta of the earlier ones, moving rigidly */
} Crossings;

/* The contact found for a pair known to cross at tstar with relative normal speed vn: at t*, or
   earlier where the pair is already within eta (checked independently), approaching, and with n on
   the side the pair started */
static PetscErrorCode CheckCrossingAt(PetscBool vf, const PetscReal x0[4][3], const PetscReal x1[4][3], PetscBool rigid, PetscReal eta, PetscReal tstar,
                                      PetscReal vn, const char what[], PetscInt i, Crossings *cr)
{
  ClothSelfContact c;
  PetscBool        hit = vf ? ClothSelfVertexFaceCCD(x0, x1, eta, &c) : ClothSelfEdgeEdgeCCD(x0, x1, eta, &c);
  PetscReal        allow, r0[3], v[3], dx[4][3], xt[4][3];

  PetscFunctionBegin;
  PetscCheck(hit, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": the crossing at t* = %.17g (normal speed %g, eta %g) was missed", what, i,
             (double)tstar, (double)vn, (double)eta);
  /* the start positions' rounding moves the crossing by ~ulp / vn; the coplanarity cubic's own
     rounding moves its root further when its slope is small (nearly parallel edges, a sliver): allow
     that too while it moves the points by less than 1e-8 of the pair's size */
  {
    PetscReal size, motion;

    Scales(x0, x1, &size, &motion);
    allow = PetscMax(1e-9 + 100 * PETSC_MACHINE_EPSILON * Big(x0, x1) / vn, 1e-8 * size / motion);
  }
  if (c.t < tstar - allow) {
    At(x0, x1, c.t, xt);
    PetscCheck(RefDistance(vf, xt) < eta + Slack(x0, x1), PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "%s %" PetscInt_FMT ": contact at t = %.17g before t* = %.17g, but the pair is %g apart there (eta %g)", what, i, (double)c.t, (double)tstar,
               (double)RefDistance(vf, xt), (double)eta);
    /* moving rigidly, the pair's distance is at least |vn (t - t*)|: within eta no more than eta / vn
       before t*. Turning, a sliver or nearly parallel edges can meet earlier (even cross: the
       plane turns with them), and only the distance says it is a contact. */
    if (rigid)
      PetscCheck((tstar - c.t) * vn <= eta + Slack(x0, x1), PETSC_COMM_SELF, PETSC_ERR_PLIB,
                 "%s %" PetscInt_FMT ": contact at t = %.17g, %g before t* = %.17g: more than eta / vn = %g", what, i, (double)c.t, (double)(tstar - c.t),
                 (double)tstar, (double)(eta / vn));
    cr->early++;
    if (c.t == 0) cr->at0++;
    if (rigid) cr->worst_early = PetscMax(cr->worst_early, (tstar - c.t) * vn / eta);
  } else {
    PetscCheck(c.t <= tstar + allow, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "%s %" PetscInt_FMT ": contact at t = %.17g, after the crossing at t* = %.17g (allowance %g)", what, i, (double)c.t, (double)tstar,
               (double)allow);
    /* at the crossing itself (the coplanar root, not a sample or t = 0 or 1 where the pair may only
       be within eta) r is ~0: the push is along the plane's normal, not along the motion */
    if (c.t > 0 && c.t < 1 && PetscAbsReal(c.t - tstar) < 1e-6) {
      PetscReal A[3], B[3], N[3];

      At(x0, x1, c.t, xt);
      for (int k = 0; k < 3; k++) {
        A[k] = vf ? xt[2][k] - xt[1][k] : xt[1][k] - xt[0][k];
        B[k] = vf ? xt[3][k] - xt[1][k] : xt[3][k] - xt[2][k];
      }
      Cross(A, B, N);
      PetscCheck(PetscAbsReal(Dot(N, c.n)) >= 0.99 * Norm(N), PETSC_COMM_SELF, PETSC_ERR_PLIB,
                 "%s %" PetscInt_FMT ": at the crossing (t = %.17g, d = %g) n is %g off the plane's normal", what, i, (double)c.t, (double)c.d,
                 (double)PetscAcosReal(PetscMin(1, PetscAbsReal(Dot(N, c.n)) / Norm(N))));
    }
    if (c.t > tstar) cr->worst_dt = PetscMax(cr->worst_dt, (c.t - tstar) / allow);
  }
  PetscCheck(c.d < eta && c.t >= 0 && c.t <= 1, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": contact t = %g, d = %g (eta %g)", what, i, (double)c.t,
             (double)c.d, (double)eta);
  PetscCheck(PetscAbsReal(Norm(c.n) - 1) < 1e-12, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": |n| = %.17g", what, i, (double)Norm(c.n));
  Combine(c.w, x0, r0);
  for (int k = 0; k < 4; k++)
    for (int j = 0; j < 3; j++) dx[k][j] = x1[k][j] - x0[k][j];
  Combine(c.w, dx, v);
  PetscCheck(Dot(c.n, r0) > 0, PETSC_COMM_SELF, PETSC_ERR_PLIB,
             "%s %" PetscInt_FMT ": n . r0 = %g <= 0 (|r0| = %g, t = %g, t* = %g): n points away from the start side", what, i, (double)Dot(c.n, r0),
             (double)Norm(r0), (double)c.t, (double)tstar);
  PetscCheck(Dot(c.n, v) < 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": n . v = %g >= 0: not approaching", what, i, (double)Dot(c.n, v));
  cr->n++;
  PetscFunctionReturn(0);
}

/* At the cloth's margin most constructed pairs start within it, and the contact is at t = 0. Again
   with a margin half the start distance (when that is above 1e-10 m): the coplanarity root itself
   must then be found, close enough to the crossing to be within that margin. */
static PetscErrorCode CheckCrossing(PetscBool vf, const PetscReal x0[4][3], const PetscReal x1[4][3], PetscBool rigid, PetscReal eta, PetscReal tstar,
                                    PetscReal vn, const char what[], PetscInt i, Crossings *cr, Crossings *tight)
{
  const PetscReal half = 0.5 * RefDistance(vf, x0);

  PetscFunctionBegin;
  PetscCall(CheckCrossingAt(vf, x0, x1, rigid, eta, tstar, vn, what, i, cr));
  if (half >= 1e-10 && half < eta)
    PetscCall(CheckCrossingAt(vf, x0, x1, rigid, half, tstar, vn, vf ? "VF crossing, tight margin" : "EE crossing, tight margin", i, tight));
  PetscFunctionReturn(0);
}

/* the crossing time: anywhere, or grazing either end of the step */
static PetscReal RandCrossingTime(void)
{
  const PetscReal u = Rand();

  if (u < 0.6) return Uniform(0, 1);
  if (u < 0.8) return LogUniform(1e-6, 1e-2);
  return 1 - LogUniform(1e-6, 1e-2);
}

/* Positions at the start and end from the ones at t* and the displacements over the step */
static void Trajectories(const PetscReal xs[4][3], const PetscReal dx[4][3], PetscReal tstar, PetscReal x0[4][3], PetscReal x1[4][3])
{
  for (int k = 0; k < 4; k++)
    for (int j = 0; j < 3; j++) {
      x0[k][j] = xs[k][j] - tstar * dx[k][j];
      x1[k][j] = xs[k][j] + (1 - tstar) * dx[k][j];
    }
}

/* g / |A x B| at time t from the positions: the side of the plane (VF) or of the other edge's line (EE) */
static PetscReal Side(PetscBool vf, const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal t)
{
  PetscReal x[4][3], A[3], B[3], C[3], N[3];

  At(x0, x1, t, x);
  for (int k = 0; k < 3; k++) {
    A[k] = vf ? x[2][k] - x[1][k] : x[1][k] - x[0][k];
    B[k] = vf ? x[3][k] - x[1][k] : x[3][k] - x[2][k];
    C[k] = vf ? x[0][k] - x[1][k] : x[0][k] - x[2][k];
  }
  Cross(A, B, N);
  return Dot(N, C) / Norm(N);
}

/* A step's motion: a translation of size D shared by points first..3, each off it by up to turn,
   and a relative velocity vrel of the crossing points, vn along N (either way) and some across it */
static void Motion(PetscReal D, PetscReal turn, int first, const PetscReal N[3], PetscReal dx[4][3], PetscReal *vn, PetscReal vrel[3])
{
  PetscReal T[3], v[3], tang;

  RandVec(D, T);
  for (int k = first; k < 4; k++) {
    RandVec(turn, dx[k]);
    Axpy(1, T, dx[k]);
  }
  *vn  = Sign() * D * (Rand() < 0.3 ? LogUniform(1e-3, 1e-1) : Uniform(0.2, 1));
  tang = D * Uniform(0, 1);
  Across(N, v);
  for (int k = 0; k < 3; k++) vrel[k] = *vn * N[k] + tang * v[k];
}

/* The vertex passes through the triangle's interior at a random t*: the triangle moves and turns a
   little, the vertex's motion relative to the point it passes through has a normal part (down to
   1e-3 of the motion: grazing) and a tangential one. Drawn again unless the vertex starts and ends
   strictly (1e-12 m, ~1e4 rounding units) on opposite sides of the plane. */
static PetscErrorCode TestVFCrossings(Crossings *cr, Crossings *tight)
{
  PetscFunctionBegin;
  for (PetscInt i = 0; i < 6000; i++) {
    PetscReal xs[4][3], dx[4][3], x0[4][3], x1[4][3], c[3], N[3], e1[3], e2[3], beta[3], T[3], v[3], vrel[3], L, D, eta, tstar, vn, tang, turn, s0, s1;

    do {
      RandCentre(c);
      L = LogUniform(3e-3, 3e-2);
      do { /* not too thin a triangle, except in one case of ten (1e-4 of its longest edge) */
        for (int k = 1; k < 4; k++) {
          RandVec(L, xs[k]);
          Axpy(1, c, xs[k]);
        }
        for (int k = 0; k < 3; k++) e1[k] = xs[2][k] - xs[1][k], e2[k] = xs[3][k] - xs[1][k];
        Cross(e1, e2, N);
      } while (Norm(N) < (i % 10 ? 0.05 : 1e-4) * PetscMax(Dot(e1, e1), Dot(e2, e2)));
      if (i % 10 == 0 && Rand() < 0.5) { /* a sliver: the third corner moved onto the line of the others, to 1e-4 */
        const PetscReal lam = Uniform(0.2, 0.8);
        PetscReal       u[3];

        Across(e1, u);
        for (int k = 0; k < 3; k++) xs[3][k] = xs[1][k] + lam * e1[k] + 1e-4 * Norm(e1) * u[k];
        for (int k = 0; k < 3; k++) e2[k] = xs[3][k] - xs[1][k];
        Cross(e1, e2, N);
      }
      Normalize(N);
      /* the point it passes through: anywhere inside, or near an edge (1e-7 .. 1e-3 of the way in) */
      {
        PetscReal a = Rand(), b = Rand();

        if (a + b > 1) a = 1 - a, b = 1 - b;
        beta[0] = 1 - a - b, beta[1] = a, beta[2] = b;
        if (Rand() < 0.3) {
          const int       m = (int)(3 * Rand()) % 3;
          const PetscReal s = LogUniform(1e-7, 1e-3), rest = beta[(m + 1) % 3] + beta[(m + 2) % 3];

          beta[(m + 1) % 3] *= (1 - s) / rest, beta[(m + 2) % 3] *= (1 - s) / rest, beta[m] = s;
        }
      }
      for (int k = 0; k < 3; k++) xs[0][k] = beta[0] * xs[1][k] + beta[1] * xs[2][k] + beta[2] * xs[3][k];
      /* the step's motion: a translation, the triangle's corners each off it by up to 'turn' */
      D    = LogUniform(1e-7, 1e-2);
      eta  = LogUniform(1e-4, 1e-3);
      turn = Rand() < 0.5 ? 0 : PetscMin(0.3 * D, 0.02 * L) * Rand();
      Motion(D, turn, 1, N, dx, &vn, vrel);
      for (int k = 0; k < 3; k++) dx[0][k] = vrel[k] + beta[0] * dx[1][k] + beta[1] * dx[2][k] + beta[2] * dx[3][k];
      tstar = RandCrossingTime();
      Trajectories(xs, dx, tstar, x0, x1);
      s0 = Side(PETSC_TRUE, x0, x1, 0), s1 = Side(PETSC_TRUE, x0, x1, 1);
      if (!(s0 * s1 < 0 && PetscAbsReal(s0) > 1e-12 && PetscAbsReal(s1) > 1e-12)) cr->redrawn++;
      else break;
    } while (1);
    PetscCall(CheckCrossing(PETSC_TRUE, x0, x1, (PetscBool)(turn == 0), eta, tstar, PetscAbsReal(vn), "VF crossing", i, cr, tight));
  }
  PetscFunctionReturn(0);
}

/* The edges pass through each other at a random t*, at random points along them (also within 1e-6
   of an end), crossing at a random angle or nearly parallel (1e-5 .. 1e-2 rad), moving and turning a
   little; drawn again unless each starts and ends strictly on opposite sides of the other's line */
static PetscErrorCode TestEECrossings(Crossings *cr, Crossings *tight)
{
  PetscFunctionBegin;
  for (PetscInt i = 0; i < 6000; i++) {
    PetscReal xs[4][3], dx[4][3], x0[4][3], x1[4][3], X[3], dp[3], dq[3], N[3], T[3], v[3], vrel[3], vcur[3], w[4], lp, lq, sp, uq, D, eta, tstar, vn, tang,
      turn, ang = 0, s0, s1;

    do {
      RandCentre(X);
      RandDir(dp);
      if (i % 3 == 0) { /* nearly parallel */
        PetscReal u[3];

        ang = LogUniform(1e-5, 1e-2);
        Across(dp, u);
        for (int k = 0; k < 3; k++) dq[k] = Sign() * (dp[k] * PetscCosReal(ang) + u[k] * PetscSinReal(ang));
      } else {
        do RandDir(dq);
        while (Cross(dp, dq, N), Norm(N) < 0.05);
      }
      Cross(dp, dq, N);
      Normalize(N);
      lp = LogUniform(3e-3, 3e-2), lq = LogUniform(3e-3, 3e-2);
      sp = Rand() < 0.2 ? (Rand() < 0.5 ? LogUniform(1e-6, 1e-3) : 1 - LogUniform(1e-6, 1e-3)) : Uniform(0, 1);
      uq = Rand() < 0.2 ? (Rand() < 0.5 ? LogUniform(1e-6, 1e-3) : 1 - LogUniform(1e-6, 1e-3)) : Uniform(0, 1);
      for (int k = 0; k < 3; k++) {
        xs[0][k] = X[k] - sp * lp * dp[k], xs[1][k] = X[k] + (1 - sp) * lp * dp[k];
        xs[2][k] = X[k] - uq * lq * dq[k], xs[3][k] = X[k] + (1 - uq) * lq * dq[k];
      }
      D    = LogUniform(1e-7, 1e-2);
      eta  = LogUniform(1e-4, 1e-3);
      turn = Rand() < 0.5 ? 0 : PetscMin(0.3 * D, (i % 3 == 0 ? 0.1 * ang : 0.02) * PetscMin(lp, lq)) * Rand();
      Motion(D, turn, 0, N, dx, &vn, vrel);
      /* shift the second edge's motion so the crossing points' relative motion is vrel */
      w[0] = 1 - sp, w[1] = sp, w[2] = -(1 - uq), w[3] = -uq;
      for (int k = 0; k < 3; k++) vcur[k] = w[0] * dx[0][k] + w[1] * dx[1][k] + w[2] * dx[2][k] + w[3] * dx[3][k];
      for (int k = 0; k < 3; k++) dx[2][k] += vcur[k] - vrel[k], dx[3][k] += vcur[k] - vrel[k];
      tstar = RandCrossingTime();
      Trajectories(xs, dx, tstar, x0, x1);
      s0 = Side(PETSC_FALSE, x0, x1, 0), s1 = Side(PETSC_FALSE, x0, x1, 1);
      if (!(s0 * s1 < 0 && PetscAbsReal(s0) > 1e-12 && PetscAbsReal(s1) > 1e-12)) cr->redrawn++;
      else break;
    } while (1);
    PetscCall(CheckCrossing(PETSC_FALSE, x0, x1, (PetscBool)(turn == 0), eta, tstar, PetscAbsReal(vn), "EE crossing", i, cr, tight));
  }
  PetscFunctionReturn(0);
}

/* ---- 3. no contact ---- */

static PetscErrorCode CheckNone(PetscBool vf, const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal eta, const char what[], PetscInt i)
{
  ClothSelfContact c;
  PetscBool        hit = vf ? ClothSelfVertexFaceCCD(x0, x1, eta, &c) : ClothSelfEdgeEdgeCCD(x0, x1, eta, &c);

  PetscFunctionBegin;
  PetscCheck(!hit, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": false contact at t = %.17g, d = %g (eta %g)", what, i, (double)c.t, (double)c.d,
             (double)eta);
  PetscFunctionReturn(0);
}

/* A frame: a point c, unit normal N and two unit directions e1, e2 in its plane */
static void RandFrame(PetscReal c[3], PetscReal N[3], PetscReal e1[3], PetscReal e2[3])
{
  RandCentre(c);
  RandDir(N);
  Across(N, e1);
  Cross(N, e1, e2);
}

/* p = c + a e1 + b e2 + h N */
static void InFrame(const PetscReal c[3], const PetscReal N[3], const PetscReal e1[3], const PetscReal e2[3], PetscReal a, PetscReal b, PetscReal h,
                    PetscReal p[3])
{
  for (int k = 0; k < 3; k++) p[k] = c[k] + a * e1[k] + b * e2[k] + h * N[k];
}

static PetscErrorCode TestNone(PetscInt counts[4])
{
  PetscFunctionBegin;
  for (PetscInt i = 0; i < 8000; i++) {
    const PetscBool vf = (PetscBool)(i % 2 == 0);
    PetscReal       x0[4][3], x1[4][3], c[3], N[3], e1[3], e2[3], T[3], L, D, eta, H, H1;

    eta = LogUniform(1e-4, 1e-3);
    L   = LogUniform(3e-3, 3e-2);
    D   = LogUniform(1e-7, 1e-2);
    RandFrame(c, N, e1, e2);
    RandVec(D, T);
    switch (i / 2 % 4) {
    case 0: /* separated: in two parallel planes more than 10 eta apart (both moving with T), each point moving within its own plane */
      H = Uniform(10.5, 50) * eta;
      for (int k = 0; k < 4; k++) {
        const PetscReal h = (vf ? k == 0 : k < 2) ? H : 0;

        InFrame(c, N, e1, e2, Uniform(-L, L), Uniform(-L, L), h, x0[k]);
        InFrame(c, N, e1, e2, Uniform(-L, L), Uniform(-L, L), h, x1[k]);
        Axpy(1, T, x1[k]);
      }
      PetscCall(CheckNone(vf, x0, x1, eta, vf ? "separated VF" : "separated EE", i));
      break;
    case 1: /* separated, any motion: farther apart at the start than the motion can close (distance changes by <= 2 max_k |dx_k - dx_0|) */
    {
      PetscReal dmove[4][3], m = 0, d0;

      for (int k = 0; k < 4; k++) {
        RandVec(L, x0[k]);
        Axpy(1, c, x0[k]);
        RandVec(D, dmove[k]);
      }
      for (int k = 1; k < 4; k++) {
        PetscReal e[3];

        for (int j = 0; j < 3; j++) e[j] = dmove[k][j] - dmove[0][j];
        m = PetscMax(m, Norm(e));
      }
      d0 = RefDistance(vf, x0);
      if (d0 <= 10 * eta + 2 * m) continue;
      for (int k = 0; k < 4; k++)
        for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j] + dmove[k][j];
      PetscCall(CheckNone(vf, x0, x1, eta, vf ? "distant VF" : "distant EE", i));
    } break;
    case 2: /* no relative motion: any pair, even touching (the vertex in the triangle, the edges crossing) or coplanar, only translated (or still) */
      for (int k = 0; k < 4; k++) {
        RandVec(L, x0[k]);
        Axpy(1, c, x0[k]);
      }
      if (Rand() < 0.5) { /* touching */
        const PetscReal a = Uniform(0, 0.5), b = Uniform(0, 0.5);

        for (int k = 0; k < 3; k++) {
          if (vf) x0[0][k] = (1 - a - b) * x0[1][k] + a * x0[2][k] + b * x0[3][k];
          else x0[1][k] = x0[0][k] + 2 * (x0[2][k] + a * (x0[3][k] - x0[2][k]) - x0[0][k]); /* p passes through a point of q */
        }
      }
      if (Rand() < 0.2) T[0] = T[1] = T[2] = 0;
      for (int k = 0; k < 4; k++)
        for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j] + T[j];
      PetscCall(CheckNone(vf, x0, x1, eta, vf ? "still VF" : "still EE", i));
      break;
    case 3: /* within eta at the start, separating along the normal (with a tangential part keeping the closest points inside) */
      H  = Uniform(0.05, 0.9) * eta;
      H1 = H + D * Uniform(0.1, 1);
      if (vf) {
        const PetscReal sa = Uniform(-0.05, 0.05) * L, sb = Uniform(-0.05, 0.05) * L;

        InFrame(c, N, e1, e2, 0, 0, H, x0[0]);
        InFrame(c, N, e1, e2, sa, sb, H1, x1[0]);
        InFrame(c, N, e1, e2, -L, -L, 0, x0[1]);
        InFrame(c, N, e1, e2, L, -0.5 * L, 0, x0[2]);
        InFrame(c, N, e1, e2, -0.5 * L, L, 0, x0[3]);
      } else {
        const PetscReal sa = Uniform(-0.05, 0.05) * L, sb = Uniform(-0.05, 0.05) * L;

        InFrame(c, N, e1, e2, -L, 0, H, x0[0]);
        InFrame(c, N, e1, e2, L, 0, H, x0[1]);
        InFrame(c, N, e1, e2, -L + sa, sb, H1, x1[0]);
        InFrame(c, N, e1, e2, L + sa, sb, H1, x1[1]);
        InFrame(c, N, e1, e2, 0, -L, 0, x0[2]);
        InFrame(c, N, e1, e2, 0, L, 0, x0[3]);
      }
      for (int k = vf ? 1 : 2; k < 4; k++)
        for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j];
      for (int k = 0; k < 4; k++) Axpy(1, T, x1[k]);
      PetscCall(CheckNone(vf, x0, x1, eta, vf ? "separating VF" : "separating EE", i));
      break;
    }
    counts[i / 2 % 4]++;
  }
  PetscFunctionReturn(0);
}

/* ---- what the root finder alone would not see ---- */

static PetscErrorCode TestSpecial(PetscInt *count)
{
  PetscFunctionBegin;
  for (PetscInt i = 0; i < 3000; i++) {
    const PetscBool  vf = (PetscBool)(i % 2 == 0);
    PetscReal        x0[4][3], x1[4][3], xt[4][3], c[3], N[3], e1[3], e2[3], T[3], L, D, eta, H;
    ClothSelfContact ct;
    PetscBool        hit;
    const char      *what = "";

    eta = LogUniform(1e-4, 1e-3);
    L   = LogUniform(3e-3, 3e-2);
    RandFrame(c, N, e1, e2);
    D = LogUniform(i / 2 % 3 ? 1e-6 : eta, 1e-2); /* ending in the margin: starting outside it */
    RandVec(D, T);
    switch (i / 2 % 3) {
    case 0: /* ends inside the margin, still approaching, never coplanar: the contact at t = 1 */
      H = Uniform(0.05, 0.9) * eta;
      if (vf) {
        InFrame(c, N, e1, e2, 0, 0, H + D, x0[0]);
        InFrame(c, N, e1, e2, 0, 0, H, x1[0]);
        InFrame(c, N, e1, e2, -L, -L, 0, x0[1]);
        InFrame(c, N, e1, e2, L, -0.5 * L, 0, x0[2]);
        InFrame(c, N, e1, e2, -0.5 * L, L, 0, x0[3]);
      } else {
        InFrame(c, N, e1, e2, -L, 0, H + D, x0[0]);
        InFrame(c, N, e1, e2, L, 0, H + D, x0[1]);
        InFrame(c, N, e1, e2, -L, 0, H, x1[0]);
        InFrame(c, N, e1, e2, L, 0, H, x1[1]);
        InFrame(c, N, e1, e2, 0, -L, 0, x0[2]);
        InFrame(c, N, e1, e2, 0, L, 0, x0[3]);
      }
      for (int k = vf ? 1 : 2; k < 4; k++)
        for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j];
      what = vf ? "VF ending in the margin" : "EE ending in the margin";
      break;
    case 1: /* coplanar throughout: the vertex slides into the triangle, an edge slides across the other, in their plane */
      if (vf) {
        InFrame(c, N, e1, e2, -L - 0.1 * L - D, 0.1 * L, 0, x0[0]);
        InFrame(c, N, e1, e2, -L + 0.1 * L, 0.1 * L, 0, x1[0]);
        InFrame(c, N, e1, e2, -L, -L, 0, x0[1]);
        InFrame(c, N, e1, e2, L, -0.5 * L, 0, x0[2]);
        InFrame(c, N, e1, e2, -L, L, 0, x0[3]);
      } else {
        const PetscReal y = Uniform(-0.9, 0.9) * L, a = -L - Uniform(0.01, 1) * D;

        InFrame(c, N, e1, e2, a, y - L, 0, x0[0]);
        InFrame(c, N, e1, e2, a, y + L, 0, x0[1]);
        InFrame(c, N, e1, e2, a + D, y - L, 0, x1[0]);
        InFrame(c, N, e1, e2, a + D, y + L, 0, x1[1]);
        InFrame(c, N, e1, e2, -L + (a + D + L) * Uniform(0.1, 0.9), 0, 0, x0[2]); /* the first edge sweeps past this end */
        InFrame(c, N, e1, e2, L, 0, 0, x0[3]);
      }
      for (int k = vf ? 1 : 2; k < 4; k++)
        for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j];
      what = vf ? "coplanar VF" : "coplanar EE";
      break;
    case 2: /* no plane: the vertex passes through a triangle of three collinear corners, an edge through a parallel one, in a plane of the line */
    {
      const PetscReal lam = Uniform(0.2, 0.8), hs = Uniform(0.01, 0.99) * D; /* crossing at t = hs / D */

      if (vf) {
        InFrame(c, N, e1, e2, -L, 0, 0, x0[1]);
        InFrame(c, N, e1, e2, L, 0, 0, x0[2]);
        InFrame(c, N, e1, e2, (2 * lam - 1) * L, 0, 0, x0[3]);
        InFrame(c, N, e1, e2, Uniform(-0.9, 0.9) * L, -hs, 0, x0[0]);
        for (int j = 0; j < 3; j++) x1[0][j] = x0[0][j] + D * e2[j];
      } else {
        InFrame(c, N, e1, e2, -L, 0, 0, x0[0]);
        InFrame(c, N, e1, e2, L, 0, 0, x0[1]);
        InFrame(c, N, e1, e2, -lam * L, -hs, 0, x0[2]);
        InFrame(c, N, e1, e2, (1 - lam) * L, -hs, 0, x0[3]);
        for (int k = 2; k < 4; k++)
          for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j] + D * e2[j];
      }
      for (int k = vf ? 1 : 0; k < (vf ? 4 : 2); k++)
        for (int j = 0; j < 3; j++) x1[k][j] = x0[k][j];
      what = vf ? "VF through a flat triangle" : "parallel EE crossing";
    } break;
    }
    for (int k = 0; k < 4; k++) Axpy(1, T, x1[k]);
    hit = vf ? ClothSelfVertexFaceCCD(x0, x1, eta, &ct) : ClothSelfEdgeEdgeCCD(x0, x1, eta, &ct);
    PetscCheck(hit, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": no contact (eta %g, motion %g)", what, i, (double)eta, (double)D);
    At(x0, x1, ct.t, xt);
    PetscCheck(RefDistance(vf, xt) < eta + Slack(x0, x1), PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "%s %" PetscInt_FMT ": contact at t = %g where the pair is %g apart (eta %g)", what, i, (double)ct.t, (double)RefDistance(vf, xt), (double)eta);
    if (i / 2 % 3 == 0) PetscCheck(ct.t == 1, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s %" PetscInt_FMT ": contact at t = %g, not 1", what, i, (double)ct.t);
    (*count)++;
  }
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  PetscInt  nd[2] = {0, 0}, none[4] = {0, 0, 0, 0}, special = 0;
  Crossings vf = {0, 0, 0, 0, 0, 0}, ee = {0, 0, 0, 0, 0, 0}, vft = {0, 0, 0, 0, 0, 0}, eet = {0, 0, 0, 0, 0, 0};

  PetscFunctionBeginUser;
  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  {
    PetscInt seed = 0;

    PetscCall(PetscOptionsGetInt(NULL, NULL, "-seed", &seed, NULL)); /* other draws, to look for failures beyond the fixed ones */
    state += (unsigned long long)seed * 0x9E3779B97F4A7C15ULL;
  }
  PetscCall(TestDistances(nd));
  PetscCall(TestVFCrossings(&vf, &vft));
  PetscCall(TestEECrossings(&ee, &eet));
  PetscCall(TestNone(none));
  PetscCall(TestSpecial(&special));
  PetscCall(
    PetscPrintf(PETSC_COMM_WORLD,
                "ccd: distances %" PetscInt_FMT " VF, %" PetscInt_FMT " EE; crossings found %" PetscInt_FMT " VF (%" PetscInt_FMT " redrawn), %" PetscInt_FMT
                " EE (%" PetscInt_FMT " redrawn), %" PetscInt_FMT " earlier within eta (%" PetscInt_FMT
                " at t = 0; moving rigidly at most %.2g eta / vn early); again at half the start distance %" PetscInt_FMT " VF, %" PetscInt_FMT
                " EE (%" PetscInt_FMT
                " earlier, rigidly at most %.2g margin / vn); after t* by at most %.2g of the allowance; n on the start side; no contact: %" PetscInt_FMT
                " separated, %" PetscInt_FMT " distant, %" PetscInt_FMT " still, %" PetscInt_FMT " separating; %" PetscInt_FMT " end/coplanar/flat contacts\n",
                nd[0], nd[1], vf.n, vf.redrawn, ee.n, ee.redrawn, vf.early + ee.early, vf.at0 + ee.at0, (double)PetscMax(vf.worst_early, ee.worst_early), vft.n,
                eet.n, vft.early + eet.early, (double)PetscMax(vft.worst_early, eet.worst_early),
                (double)PetscMax(PetscMax(vf.worst_dt, ee.worst_dt), PetscMax(vft.worst_dt, eet.worst_dt)), none[0], none[1], none[2], none[3], special));
  PetscCall(PetscFinalize());
  return 0;
}
