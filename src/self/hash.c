/* The uniform-grid spatial hash of hash.h */
#include "hash.h"

/* Cell coordinates beyond this stay out of the grid: their products in the hash and the query's
   loops stay far from overflow */
#define CELL_LIMIT 1073741824.0

struct _ClothSelfHash {
  PetscInt   n;        /* boxes of the last build */
  PetscInt   nalloc;   /* capacity of the per-box arrays */
  PetscReal  cell;     /* the last build's cell size */
  PetscReal *boxes;    /* 6 per box: a copy, so the caller's array may change between queries */
  PetscInt  *stamp;    /* per box: the query that last tested it (de-duplicates a query's visits) */
  PetscInt  *result;   /* per box: a query's answer */
  PetscInt  *oversize; /* the boxes kept out of the grid, noversize of them */
  PetscInt   noversize;
  PetscInt   nbuckets; /* this build's table size, a power of two */
  PetscInt   balloc;   /* capacity of start */
  PetscInt  *start;    /* nbuckets + 1: bucket h's entries are entries[start[h] .. start[h + 1]) */
  PetscInt   nentries; /* (cell, box) pairs of this build */
  PetscInt   ealloc;   /* capacity of entries */
  PetscInt  *entries;  /* the box of each pair, by bucket, in increasing box order within one */
  PetscInt64 lo[3];    /* the cells the gridded boxes cover, lo..hi per axis: queries are clamped to them */
  PetscInt64 hi[3];
  PetscInt   query;    /* the current query's stamp */
  PetscInt64 tests;    /* box-overlap tests since the last build */
  PetscInt   cells;    /* non-empty buckets */
  PetscInt   largest;  /* the fullest bucket's entries */
  PetscBool  unsorted; /* queries list their boxes in the order met (ClothSelfHashSetSorted) */
};

/* Teschner et al.'s three-prime mix, then Murmur3's 64-bit finalizer: the table is a power of two
   and takes the low bits, which in the products alone depend only on the coordinates' low bits
   (cells a table's size apart would always share a bucket) */
static inline PetscInt Bucket(PetscInt64 i, PetscInt64 j, PetscInt64 k, PetscInt mask)
{
  uint64_t h = ((uint64_t)i * 73856093u) ^ ((uint64_t)j * 19349663u) ^ ((uint64_t)k * 83492791u);

  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ULL;
  h ^= h >> 33;
  return (PetscInt)(h & (uint64_t)mask);
}

/* closed intervals: boxes that touch overlap */
static inline PetscBool Overlap(const PetscReal a[6], const PetscReal b[6])
{
  return (a[0] <= b[3] && b[0] <= a[3] && a[1] <= b[4] && b[1] <= a[4] && a[2] <= b[5] && b[2] <= a[5]) ? PETSC_TRUE : PETSC_FALSE;
}

/* The cells a box covers (lo x, y, z, hi x, y, z), or gridded false: too many of them, or beyond
   CELL_LIMIT. Build's two passes call it on the same box and must agree: it depends on nothing else. */
static PetscErrorCode CellRange(const PetscReal box[6], PetscReal cell, PetscInt64 c[6], PetscBool *gridded)
{
  PetscReal ncells = 1;

  PetscFunctionBegin;
  *gridded = PETSC_FALSE;
  for (PetscInt d = 0; d < 3; d++) {
    const PetscReal lo = PetscFloorReal(box[d] / cell), hi = PetscFloorReal(box[3 + d] / cell);

    /* a quotient that overflowed is infinite and fails here too */
    if (!(lo >= -CELL_LIMIT && hi <= CELL_LIMIT) || hi - lo + 1 > CLOTH_SELF_HASH_MAX_SPAN) PetscFunctionReturn(0);
    ncells *= hi - lo + 1;
    c[d]     = (PetscInt64)lo;
    c[3 + d] = (PetscInt64)hi;
  }
  *gridded = ncells <= CLOTH_SELF_HASH_MAX_CELLS ? PETSC_TRUE : PETSC_FALSE;
  PetscFunctionReturn(0);
}

/* A finite box with lo <= hi, or an error naming the coordinate; what is the box's name in the message */
static PetscErrorCode CheckBox(const PetscReal box[6], const char what[], PetscInt b)
{
  static const char *const axis[] = {"x", "y", "z"};

  PetscFunctionBegin;
  for (PetscInt d = 0; d < 6; d++)
    PetscCheck(!PetscIsInfOrNanReal(box[d]), PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "%s %" PetscInt_FMT ": its %s %s is %g, not finite", what, b,
               d < 3 ? "lo" : "hi", axis[d % 3], (double)box[d]);
  for (PetscInt d = 0; d < 3; d++)
    PetscCheck(box[d] <= box[3 + d], PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "%s %" PetscInt_FMT ": its lo %s %g is above its hi %g", what, b, axis[d],
               (double)box[d], (double)box[3 + d]);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfHashCreate(ClothSelfHash *hash)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(hash));
  for (PetscInt d = 0; d < 3; d++) (*hash)->lo[d] = 1, (*hash)->hi[d] = 0; /* empty */
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfHashBuild(ClothSelfHash hash, PetscInt n, const PetscReal boxes[], PetscReal cell)
{
  PetscInt64 c[6], nentries = 0;
  PetscBool  gridded;
  PetscInt   nbuckets = 64, mask, *start;

  PetscFunctionBegin;
  /* every check before anything changes, so a refused build leaves the last one usable */
  PetscCheck(!PetscIsInfOrNanReal(cell) && cell > 0, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "The hash's cell size is %g: it must be positive and finite",
             (double)cell);
  PetscCheck(n >= 0, PETSC_COMM_SELF, PETSC_ERR_ARG_OUTOFRANGE, "%" PetscInt_FMT " boxes: the count cannot be negative", n);
  PetscCheck(n <= PETSC_MAX_INT / 4, PETSC_COMM_SELF, PETSC_ERR_SUP, "%" PetscInt_FMT " boxes: too many for the table's size in a PetscInt", n);
  PetscCheck(boxes || !n, PETSC_COMM_SELF, PETSC_ERR_ARG_NULL, "%" PetscInt_FMT " boxes, but no array of them", n);
  for (PetscInt b = 0; b < n; b++) PetscCall(CheckBox(&boxes[6 * b], "Box", b));
  for (PetscInt b = 0; b < n; b++) {
    PetscCall(CellRange(&boxes[6 * b], cell, c, &gridded));
    if (gridded) nentries += (c[3] - c[0] + 1) * (c[4] - c[1] + 1) * (c[5] - c[2] + 1);
  }
  PetscCheck(nentries <= PETSC_MAX_INT, PETSC_COMM_SELF, PETSC_ERR_SUP, "%" PetscInt64_FMT " (cell, box) pairs: too many for a PetscInt; use a larger cell",
             nentries);
  while (nbuckets < 2 * n) nbuckets *= 2;
  mask = nbuckets - 1;

  /* the arrays grow by half again, so a slowly growing n does not allocate every build */
  if (n > hash->nalloc) {
    const PetscInt m = PetscMax(n, hash->nalloc + hash->nalloc / 2);

    PetscCall(PetscFree4(hash->boxes, hash->stamp, hash->result, hash->oversize));
    PetscCall(PetscMalloc4(6 * m, &hash->boxes, m, &hash->stamp, m, &hash->result, m, &hash->oversize));
    PetscCall(PetscArrayzero(hash->stamp, m));
    hash->query  = 0;
    hash->nalloc = m;
  }
  if (nbuckets + 1 > hash->balloc) {
    PetscCall(PetscFree(hash->start));
    PetscCall(PetscMalloc1(nbuckets + 1, &hash->start));
    hash->balloc = nbuckets + 1;
  }
  if (nentries > hash->ealloc) {
    const PetscInt m = (PetscInt)PetscMin((PetscInt64)PETSC_MAX_INT, PetscMax(nentries, hash->ealloc + (PetscInt64)hash->ealloc / 2));

    PetscCall(PetscFree(hash->entries));
    PetscCall(PetscMalloc1(m, &hash->entries));
    hash->ealloc = m;
  }
  hash->n         = n;
  hash->cell      = cell;
  hash->nbuckets  = nbuckets;
  hash->nentries  = (PetscInt)nentries;
  hash->noversize = 0;
  hash->tests     = 0;
  if (n) PetscCall(PetscArraycpy(hash->boxes, boxes, 6 * n));
  for (PetscInt d = 0; d < 3; d++) hash->lo[d] = 1, hash->hi[d] = 0;

  /* counting sort: count per bucket (shifted by one), prefix sum, fill */
  start = hash->start;
  PetscCall(PetscArrayzero(start, nbuckets + 1));
  for (PetscInt b = 0; b < n; b++) {
    PetscCall(CellRange(&boxes[6 * b], cell, c, &gridded));
    if (!gridded) {
      hash->oversize[hash->noversize++] = b;
      continue;
    }
    for (PetscInt d = 0; d < 3; d++) {
      if (hash->lo[d] > hash->hi[d]) hash->lo[d] = c[d], hash->hi[d] = c[3 + d];
      hash->lo[d] = PetscMin(hash->lo[d], c[d]);
      hash->hi[d] = PetscMax(hash->hi[d], c[3 + d]);
    }
    for (PetscInt64 k = c[2]; k <= c[5]; k++)
      for (PetscInt64 j = c[1]; j <= c[4]; j++)
        for (PetscInt64 i = c[0]; i <= c[3]; i++) start[Bucket(i, j, k, mask) + 1]++;
  }
  for (PetscInt h = 0; h < nbuckets; h++) start[h + 1] += start[h];
  /* filling advances start[h] to bucket h's end, bucket h + 1's start: shifted back after */
  for (PetscInt b = 0; b < n; b++) {
    PetscCall(CellRange(&boxes[6 * b], cell, c, &gridded));
    if (!gridded) continue;
    for (PetscInt64 k = c[2]; k <= c[5]; k++)
      for (PetscInt64 j = c[1]; j <= c[4]; j++)
        for (PetscInt64 i = c[0]; i <= c[3]; i++) hash->entries[start[Bucket(i, j, k, mask)]++] = b;
  }
  for (PetscInt h = nbuckets; h > 0; h--) start[h] = start[h - 1];
  start[0] = 0;

  hash->cells   = 0;
  hash->largest = 0;
  for (PetscInt h = 0; h < nbuckets; h++) {
    const PetscInt size = start[h + 1] - start[h];

    if (size) hash->cells++;
    hash->largest = PetscMax(hash->largest, size);
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfHashQuery(ClothSelfHash hash, const PetscReal box[6], PetscInt *count, const PetscInt **items)
{
  const PetscReal *boxes = hash->boxes;
  PetscInt         m = 0, mask = hash->nbuckets - 1, ngridded = hash->n - hash->noversize;
  PetscInt64       lo[3], hi[3];
  PetscBool        ingrid = ngridded > 0 ? PETSC_TRUE : PETSC_FALSE;
  PetscReal        ncells = 1;

  PetscFunctionBegin;
  PetscCheck(box, PETSC_COMM_SELF, PETSC_ERR_ARG_NULL, "No query box");
  PetscCall(CheckBox(box, "Query box", 0));
  *count = 0;
  *items = hash->result;
  if (!hash->n) PetscFunctionReturn(0);
  if (hash->query == PETSC_MAX_INT) {
    PetscCall(PetscArrayzero(hash->stamp, hash->nalloc));
    hash->query = 0;
  }
  hash->query++;

  /* the query's cells, clamped to the grid's: in reals first, as its coordinates may be beyond CELL_LIMIT */
  for (PetscInt d = 0; d < 3 && ingrid; d++) {
    const PetscReal qlo = PetscFloorReal(box[d] / hash->cell), qhi = PetscFloorReal(box[3 + d] / hash->cell);

    if (qlo > (PetscReal)hash->hi[d] || qhi < (PetscReal)hash->lo[d]) ingrid = PETSC_FALSE;
    else {
      lo[d] = qlo < (PetscReal)hash->lo[d] ? hash->lo[d] : (PetscInt64)qlo;
      hi[d] = qhi > (PetscReal)hash->hi[d] ? hash->hi[d] : (PetscInt64)qhi;
      ncells *= (PetscReal)(hi[d] - lo[d] + 1);
    }
  }

  /* a query over more cells than there are boxes: testing every box is cheaper, and sorted already */
  if (ingrid && ncells > ngridded) {
    for (PetscInt b = 0; b < hash->n; b++)
      if (Overlap(&boxes[6 * b], box)) hash->result[m++] = b;
    hash->tests += hash->n;
    *count = m;
    PetscFunctionReturn(0);
  }

  for (PetscInt o = 0; o < hash->noversize; o++) {
    const PetscInt b = hash->oversize[o];

    if (Overlap(&boxes[6 * b], box)) hash->result[m++] = b;
  }
  hash->tests += hash->noversize;
  if (ingrid) {
    const PetscInt *start = hash->start, *entries = hash->entries;
    PetscInt       *stamp = hash->stamp, query = hash->query;

    for (PetscInt64 k = lo[2]; k <= hi[2]; k++)
      for (PetscInt64 j = lo[1]; j <= hi[1]; j++)
        for (PetscInt64 i = lo[0]; i <= hi[0]; i++) {
          const PetscInt h = Bucket(i, j, k, mask);

          for (PetscInt e = start[h]; e < start[h + 1]; e++) {
            const PetscInt b = entries[e];

            /* a box in several of the cells, or a bucket met twice: tested once */
            if (stamp[b] == query) continue;
            stamp[b] = query;
            hash->tests++;
            if (Overlap(&boxes[6 * b], box)) hash->result[m++] = b;
          }
        }
  }
  if (!hash->unsorted) PetscCall(PetscSortInt(m, hash->result));
  *count = m;
  PetscFunctionReturn(0);
}

/* Whether queries sort their boxes (the default) or list them in the order they were met, which
   is deterministic too and spares a caller that does not need the order the sort */
PetscErrorCode ClothSelfHashSetSorted(ClothSelfHash hash, PetscBool sorted)
{
  PetscFunctionBegin;
  hash->unsorted = (PetscBool)!sorted;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfHashDestroy(ClothSelfHash *hash)
{
  PetscFunctionBegin;
  if (!*hash) PetscFunctionReturn(0);
  PetscCall(PetscFree4((*hash)->boxes, (*hash)->stamp, (*hash)->result, (*hash)->oversize));
  PetscCall(PetscFree((*hash)->start));
  PetscCall(PetscFree((*hash)->entries));
  PetscCall(PetscFree(*hash));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfHashGetStats(ClothSelfHash hash, PetscInt *cells, PetscInt *largest)
{
  PetscFunctionBegin;
  if (cells) *cells = hash->cells;
  if (largest) *largest = hash->largest;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfHashGetCost(ClothSelfHash hash, PetscInt64 *tests, PetscInt *oversize)
{
  PetscFunctionBegin;
  if (tests) *tests = hash->tests;
  if (oversize) *oversize = hash->noversize;
  PetscFunctionReturn(0);
}
