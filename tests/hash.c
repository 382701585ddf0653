static char help[] = "The self-collision broad phase (src/self/hash.c): every query of the spatial hash equals the brute-force list of overlapping boxes,\n"
                     "touching boxes overlap, rebuilds reuse the arrays, an oversize box is found, bad input is refused, and the overlap tests\n"
                     "per box stay bounded on a cloth-like grid as it grows.\n";
#include "../src/self/hash.h"

/* Knuth's MMIX LCG, its top 53 bits as a real in [0, 1) */
static PetscReal Uniform(uint64_t *state)
{
  *state = *state * 6364136223846793005ULL + 1442695040888963407ULL;
  return (PetscReal)(*state >> 11) * 0x1.0p-53;
}

static PetscBool Overlap(const PetscReal a[6], const PetscReal b[6])
{
  for (int d = 0; d < 3; d++)
    if (a[d] > b[3 + d] || b[d] > a[3 + d]) return PETSC_FALSE;
  return PETSC_TRUE;
}

/* n boxes centred in [lo, hi)^3: a size log-uniform in [hmin, hmax] for each, half of it to all of it on each axis, every 16th a point */
static PetscErrorCode RandomBoxes(uint64_t *state, PetscInt n, PetscReal lo, PetscReal hi, PetscReal hmin, PetscReal hmax, PetscReal boxes[])
{
  PetscFunctionBegin;
  for (PetscInt b = 0; b < n; b++) {
    const PetscReal size = b % 16 == 15 ? 0 : hmin * PetscPowReal(hmax / hmin, Uniform(state));

    for (int d = 0; d < 3; d++) {
      const PetscReal c = lo + (hi - lo) * Uniform(state), h = size * (0.5 + 0.5 * Uniform(state));

      boxes[6 * b + d]     = c - h;
      boxes[6 * b + 3 + d] = c + h;
    }
  }
  PetscFunctionReturn(0);
}

/* Every query against the hash (built of the n boxes) answers the brute-force list exactly; found
   adds up the answers' sizes */
static PetscErrorCode CheckQueries(ClothSelfHash hash, PetscInt n, const PetscReal boxes[], PetscInt nq, const PetscReal queries[], const char what[],
                                   PetscInt64 *found)
{
  PetscInt *expect;

  PetscFunctionBegin;
  PetscCall(PetscMalloc1(n + 1, &expect));
  for (PetscInt q = 0; q < nq; q++) {
    const PetscReal *box = &queries[6 * q];
    const PetscInt  *items;
    PetscInt         m = 0, count;

    for (PetscInt b = 0; b < n; b++)
      if (Overlap(&boxes[6 * b], box)) expect[m++] = b;
    PetscCall(ClothSelfHashQuery(hash, box, &count, &items));
    PetscCheck(count == m, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s, query %" PetscInt_FMT ": %" PetscInt_FMT " boxes, brute force finds %" PetscInt_FMT, what, q,
               count, m);
    for (PetscInt i = 0; i < m; i++)
      PetscCheck(items[i] == expect[i], PETSC_COMM_SELF, PETSC_ERR_PLIB,
                 "%s, query %" PetscInt_FMT ": item %" PetscInt_FMT " is box %" PetscInt_FMT ", brute force's is %" PetscInt_FMT, what, q, i, items[i],
                 expect[i]);
    if (found) *found += m;
  }
  PetscCall(PetscFree(expect));
  PetscFunctionReturn(0);
}

/* The allocations PETSc makes while a counter is on: the hash must not allocate in a rebuild that fits nor in a query */
static PetscErrorCode (*TrMalloc)(size_t, PetscBool, int, const char[], const char[], void **);
static PetscInt mallocs;

static PetscErrorCode CountingMalloc(size_t size, PetscBool clear, int line, const char function[], const char file[], void **result)
{
  mallocs++;
  return (*TrMalloc)(size, clear, line, function, file, result);
}

static PetscErrorCode CountMallocs(PetscBool on)
{
  PetscFunctionBegin;
  if (on) {
    TrMalloc      = PetscTrMalloc;
    PetscTrMalloc = CountingMalloc;
    mallocs       = 0;
  } else PetscTrMalloc = TrMalloc;
  PetscFunctionReturn(0);
}

/* 1. Thousands of random boxes, tiny to a few cells, negative coordinates, at several cell sizes */
static PetscErrorCode TestRandom(ClothSelfHash hash, PetscInt64 *found)
{
  const PetscInt  n = 2000, nq = 1000;
  const PetscReal cells[] = {0.04, 0.3, 1.1, 4.0};
  PetscReal      *boxes, *queries;
  PetscInt        oversize;
  uint64_t        state = 12345;
  char            what[64];

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(6 * n, &boxes, 6 * (n + nq), &queries));
  PetscCall(RandomBoxes(&state, n, -2, 1, 1e-5, 0.6, boxes));
  /* the boxes themselves, then others of the same kind, some reaching past the boxes' region */
  PetscCall(PetscArraycpy(queries, boxes, 6 * n));
  PetscCall(RandomBoxes(&state, nq, -2.5, 1.5, 1e-5, 1.0, &queries[6 * n]));
  for (PetscInt c = 0; c < 4; c++) {
    PetscCall(ClothSelfHashBuild(hash, n, boxes, cells[c]));
    PetscCall(PetscSNPrintf(what, sizeof(what), "random boxes, cell %g", (double)cells[c]));
    PetscCall(CountMallocs(PETSC_TRUE));
    PetscCall(CheckQueries(hash, n, boxes, n + nq, queries, what, found));
    PetscCall(CountMallocs(PETSC_FALSE));
    PetscCall(ClothSelfHashGetCost(hash, NULL, &oversize));
    PetscCheck(c > 0 || oversize > 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s: no box is oversize, which this cell is meant to test", what);
    /* CheckQueries' own array is the one allowed */
    PetscCheck(mallocs <= 1, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s: %" PetscInt_FMT " allocations in the queries", what, mallocs - 1);
  }
  PetscCall(PetscFree2(boxes, queries));
  PetscFunctionReturn(0);
}

/* 2. Boxes that touch at a face, an edge or a corner overlap; one a hair away does not */
static PetscErrorCode TestTouching(ClothSelfHash hash)
{
  const PetscReal boxes[] = {
    0,  0,  0,        1,  1, 1, /* 0 */
    1,  0,  0,        2,  1, 1, /* 1: 0's face x = 1 */
    2,  1,  1,        3,  2, 2, /* 2: 1's corner (2, 1, 1) */
    -1, -1, -1,       0,  0, 0, /* 3: 0's corner (0, 0, 0) */
    -2, -1, -1,       -1, 0, 0, /* 4: 3's face x = -1 */
    0,  0,  1 + 1e-9, 1,  1, 2, /* 5: 1e-9 above 0 */
    1,  1,  0,        2,  2, 1, /* 6: 0's edge x = 1, y = 1, and 1's face y = 1 */
  };
  const PetscInt expect[][5] = {
    {0, 1,  3,  6,  -1},
    {0, 1,  2,  6,  -1},
    {1, 2,  6,  -1, -1},
    {0, 3,  4,  -1, -1},
    {3, 4,  -1, -1, -1},
    {5, -1, -1, -1, -1},
    {0, 1,  2,  6,  -1},
  };
  const PetscReal cells[] = {1.0, 0.25, 0.3, 7.0, 1e-3};
  const PetscReal point[] = {1, 0.5, 0.5, 1, 0.5, 0.5}; /* on the face between 0 and 1 */
  char            what[64];

  PetscFunctionBegin;
  for (PetscInt c = 0; c < 5; c++) {
    const PetscInt *items;
    PetscInt        count;

    PetscCall(ClothSelfHashBuild(hash, 7, boxes, cells[c]));
    for (PetscInt b = 0; b < 7; b++) {
      PetscInt m = 0;

      PetscCall(ClothSelfHashQuery(hash, &boxes[6 * b], &count, &items));
      while (expect[b][m] >= 0) m++;
      PetscCheck(count == m, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Touching boxes, cell %g: box %" PetscInt_FMT " meets %" PetscInt_FMT ", not %" PetscInt_FMT,
                 (double)cells[c], b, count, m);
      for (PetscInt i = 0; i < m; i++)
        PetscCheck(items[i] == expect[b][i], PETSC_COMM_SELF, PETSC_ERR_PLIB,
                   "Touching boxes, cell %g: box %" PetscInt_FMT "'s item %" PetscInt_FMT " is %" PetscInt_FMT ", not %" PetscInt_FMT, (double)cells[c], b, i,
                   items[i], expect[b][i]);
    }
    PetscCall(ClothSelfHashQuery(hash, point, &count, &items));
    PetscCheck(count == 2 && items[0] == 0 && items[1] == 1, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "Touching boxes, cell %g: the point on the face meets %" PetscInt_FMT " boxes, not 0 and 1", (double)cells[c], count);
    PetscCall(PetscSNPrintf(what, sizeof(what), "touching boxes, cell %g", (double)cells[c]));
    PetscCall(CheckQueries(hash, 7, boxes, 7, boxes, what, NULL));
  }
  PetscFunctionReturn(0);
}

/* 3. Rebuilds with fewer, then as many, then more boxes: right answers, and none allocates until n grows */
static PetscErrorCode TestRebuild(ClothSelfHash hash)
{
  const PetscInt  sizes[] = {3000, 150, 3000, 2900, 6000}, nq = 400;
  const PetscReal cells[] = {0.2, 0.5, 0.2, 0.35, 0.2};
  PetscReal      *boxes, *queries;
  uint64_t        state = 777;
  char            what[64];

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(6 * 6000, &boxes, 6 * nq, &queries));
  PetscCall(RandomBoxes(&state, nq, -2.5, 2.5, 1e-4, 0.5, queries));
  for (PetscInt r = 0; r < 5; r++) {
    PetscCall(RandomBoxes(&state, sizes[r], -2, 2, 1e-4, 0.4, boxes));
    PetscCall(CountMallocs(PETSC_TRUE));
    PetscCall(ClothSelfHashBuild(hash, sizes[r], boxes, cells[r]));
    PetscCall(CountMallocs(PETSC_FALSE));
    PetscCheck(r == 0 || r == 4 || mallocs == 0, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "Rebuild %" PetscInt_FMT " of %" PetscInt_FMT " boxes: %" PetscInt_FMT " allocations, after a build of 3000", r, sizes[r], mallocs);
    PetscCall(PetscSNPrintf(what, sizeof(what), "rebuild %d of %d boxes", (int)r, (int)sizes[r]));
    PetscCall(CheckQueries(hash, sizes[r], boxes, nq, queries, what, NULL));
    PetscCall(CheckQueries(hash, sizes[r], boxes, PetscMin(sizes[r], 300), boxes, what, NULL));
  }
  PetscCall(PetscFree2(boxes, queries));
  PetscFunctionReturn(0);
}

/* 4. A huge box, and one far beyond the grid's integer range, among small ones: each found by every query that meets it */
static PetscErrorCode TestHuge(ClothSelfHash hash)
{
  const PetscInt  n = 1500, huge = 700, far = 3, nq = 600;
  const PetscReal hugebox[] = {-50, -50, -50, 0.3, 80, 80}, farbox[] = {1e25, 1e25, -1e25, 2e25, 2e25, -1e25 + 1e10};
  const PetscReal everything[] = {-1e300, -1e300, -1e300, 1e300, 1e300, 1e300};
  PetscReal      *boxes, *queries;
  PetscInt        cells, largest, oversize, hits = 0, count;
  const PetscInt *items;
  uint64_t        state = 4242;
  PetscInt64      found = 0;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(6 * n, &boxes, 6 * (nq + 2), &queries));
  PetscCall(RandomBoxes(&state, n, -2, 2, 1e-3, 0.05, boxes));
  PetscCall(PetscArraycpy(&boxes[6 * huge], hugebox, 6));
  PetscCall(PetscArraycpy(&boxes[6 * far], farbox, 6));
  PetscCall(RandomBoxes(&state, nq, -2.2, 2.2, 1e-3, 0.2, queries));
  PetscCall(PetscArraycpy(&queries[6 * nq], farbox, 6));
  PetscCall(PetscArraycpy(&queries[6 * (nq + 1)], everything, 6));
  PetscCall(ClothSelfHashBuild(hash, n, boxes, 0.1));
  PetscCall(ClothSelfHashGetStats(hash, &cells, &largest));
  PetscCall(ClothSelfHashGetCost(hash, NULL, &oversize));
  PetscCheck(oversize == 2, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Huge box: %" PetscInt_FMT " boxes kept out of the grid, not 2 (the huge one and the far one)",
             oversize);
  PetscCheck(largest < 40, PETSC_COMM_SELF, PETSC_ERR_PLIB,
             "Huge box: the fullest bucket has %" PetscInt_FMT " entries (of %" PetscInt_FMT " boxes in %" PetscInt_FMT " cells)", largest, n, cells);
  PetscCall(CheckQueries(hash, n, boxes, nq + 2, queries, "huge box", &found));
  for (PetscInt q = 0; q < nq + 2; q++) {
    PetscBool in = PETSC_FALSE;

    PetscCall(ClothSelfHashQuery(hash, &queries[6 * q], &count, &items));
    for (PetscInt i = 0; i < count; i++) in = in || items[i] == huge;
    PetscCheck(in == Overlap(hugebox, &queries[6 * q]), PETSC_COMM_SELF, PETSC_ERR_PLIB, "Huge box: query %" PetscInt_FMT " %s it", q, in ? "finds" : "misses");
    hits += in;
  }
  PetscCheck(hits > nq / 2 && hits < nq, PETSC_COMM_SELF, PETSC_ERR_PLIB,
             "Huge box: %" PetscInt_FMT " of %" PetscInt_FMT " queries meet it: the test does not test", hits, nq);
  PetscCall(ClothSelfHashQuery(hash, farbox, &count, &items));
  PetscCheck(count == 1 && items[0] == far, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Far box: its own query finds %" PetscInt_FMT " boxes", count);
  PetscCall(ClothSelfHashQuery(hash, everything, &count, &items));
  PetscCheck(count == n, PETSC_COMM_SELF, PETSC_ERR_PLIB, "The query of everything finds %" PetscInt_FMT " of %" PetscInt_FMT " boxes", count, n);
  PetscCall(PetscFree2(boxes, queries));
  PetscFunctionReturn(0);
}

/* 5. A NaN or infinite coordinate, lo above hi, and a cell not positive: refused, and the last build still answers */
static PetscErrorCode TestRefused(ClothSelfHash hash, PetscInt *refused)
{
  PetscReal       boxes[]    = {0, 0, 0, 1, 1, 1, 0.5, 0.5, 0.5, 2, 2, 2, 5, 5, 5, 6, 6, 6};
  const PetscReal badcells[] = {0, -1, (PetscReal)INFINITY, NAN};
  const PetscInt *items;
  PetscInt        count;
  PetscErrorCode  ierr;

  PetscFunctionBegin;
  *refused = 0;
  PetscCall(ClothSelfHashBuild(hash, 3, boxes, 0.5));
  for (PetscInt t = 0; t < 8; t++) {
    PetscReal bad[18];

    PetscCall(PetscArraycpy(bad, boxes, 18));
    if (t < 4) {
      PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
      ierr = ClothSelfHashBuild(hash, 3, boxes, badcells[t]);
      PetscCall(PetscPopErrorHandler());
      PetscCheck(ierr, PETSC_COMM_SELF, PETSC_ERR_PLIB, "A cell of %g is accepted", (double)badcells[t]);
    } else {
      if (t == 4) bad[7] = NAN;
      if (t == 5) bad[15] = -(PetscReal)INFINITY;
      if (t == 6) bad[2] = 1.5; /* lo z above hi z */
      if (t == 7) bad[3] = NAN; /* in the query's box */
      PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
      if (t < 7) ierr = ClothSelfHashBuild(hash, 3, bad, 0.5);
      else ierr = ClothSelfHashQuery(hash, bad, &count, &items);
      PetscCall(PetscPopErrorHandler());
      PetscCheck(ierr, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Bad box %" PetscInt_FMT " is accepted", t - 4);
    }
    PetscCheck(ierr == PETSC_ERR_ARG_OUTOFRANGE, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Bad input %" PetscInt_FMT ": error %d, not PETSC_ERR_ARG_OUTOFRANGE", t,
               (int)ierr);
    (*refused)++;
    PetscCall(ClothSelfHashQuery(hash, &boxes[6], &count, &items));
    PetscCheck(count == 2 && items[0] == 0 && items[1] == 1, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "After refused input %" PetscInt_FMT ", box 1 meets %" PetscInt_FMT " boxes, not 0 and 1", t, count);
  }
  PetscFunctionReturn(0);
}

/* 6. The cost, counted and not timed: a flat N x N particle grid of spacing 1/N, boxes of half-width 0.6/N, cells of 2/N,
   each box queried once. The overlap tests per box (the hash's counter) must stay bounded as n grows. */
static PetscErrorCode TestCost(ClothSelfHash hash, PetscReal perbox[3])
{
  const PetscInt sizes[] = {64, 128, 256};
  PetscReal     *boxes;

  PetscFunctionBegin;
  PetscCall(PetscMalloc1(6 * 256 * 256, &boxes));
  for (PetscInt s = 0; s < 3; s++) {
    const PetscInt  N = sizes[s], n = N * N;
    const PetscReal h = 1.0 / N;
    PetscInt        cells, largest;
    PetscInt64      tests, found = 0;

    for (PetscInt j = 0; j < N; j++)
      for (PetscInt i = 0; i < N; i++) {
        const PetscReal x[3] = {i * h, j * h, 0};

        for (int d = 0; d < 3; d++) {
          boxes[6 * (j * N + i) + d]     = x[d] - 0.6 * h;
          boxes[6 * (j * N + i) + 3 + d] = x[d] + 0.6 * h;
        }
      }
    PetscCall(ClothSelfHashBuild(hash, n, boxes, 2 * h));
    for (PetscInt j = 0; j < N; j++)
      for (PetscInt i = 0; i < N; i++) {
        const PetscInt *items;
        PetscInt        count, expect = (1 + (i > 0) + (i < N - 1)) * (1 + (j > 0) + (j < N - 1)); /* the 3 x 3 neighbours inside the grid */

        PetscCall(ClothSelfHashQuery(hash, &boxes[6 * (j * N + i)], &count, &items));
        PetscCheck(count == expect, PETSC_COMM_SELF, PETSC_ERR_PLIB,
                   "Grid %" PetscInt_FMT "^2: particle (%" PetscInt_FMT ", %" PetscInt_FMT ") meets %" PetscInt_FMT " boxes, not %" PetscInt_FMT, N, i, j,
                   count, expect);
        found += count;
      }
    PetscCall(ClothSelfHashGetCost(hash, &tests, NULL));
    PetscCall(ClothSelfHashGetStats(hash, &cells, &largest));
    perbox[s] = (PetscReal)tests / n;
    PetscCheck(perbox[s] < 50, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "Grid %" PetscInt_FMT "^2: %g overlap tests per box (%" PetscInt64_FMT " in all, %" PetscInt64_FMT " found), not below 50", N, (double)perbox[s],
               tests, found);
    PetscCheck(largest <= 64, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Grid %" PetscInt_FMT "^2: the fullest bucket has %" PetscInt_FMT " entries", N, largest);
  }
  /* bounded, not merely below 50 at these sizes: no growth from 64^2 to 256^2 beyond noise of the hash's collisions */
  PetscCheck(perbox[2] < 1.25 * perbox[0], PETSC_COMM_SELF, PETSC_ERR_PLIB, "Overlap tests per box grow with n: %g at 64^2, %g at 256^2", (double)perbox[0],
             (double)perbox[2]);
  PetscCall(PetscFree(boxes));
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  ClothSelfHash hash;
  PetscInt64    found = 0;
  PetscInt      refused;
  PetscReal     perbox[3];

  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(ClothSelfHashCreate(&hash));
  PetscCall(TestRandom(hash, &found));
  PetscCall(TestTouching(hash));
  PetscCall(TestRebuild(hash));
  PetscCall(TestHuge(hash));
  PetscCall(TestRefused(hash, &refused));
  PetscCall(TestCost(hash, perbox));
  PetscCall(ClothSelfHashDestroy(&hash));
  PetscCheck(!hash, PETSC_COMM_SELF, PETSC_ERR_PLIB, "ClothSelfHashDestroy left the pointer set");
  PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                        "hash: random queries match brute force (%" PetscInt64_FMT " overlaps at 4 cell sizes), touching, rebuilds, oversize, %" PetscInt_FMT
                        " bad inputs refused; overlap tests per box %.2f, %.2f, %.2f at 64^2, 128^2, 256^2\n",
                        found, refused, (double)perbox[0], (double)perbox[1], (double)perbox[2]));
  PetscCall(PetscFinalize());
  return 0;
}
