/* What a rank sees of the cloth for self-collision in one round: its owned particles and the
   mesh's ghosts, the triangles of its faces (each quad a, b, c, d as a, b, c and a, c, d, as
   hycloth.intersections splits them), and a halo from the other ranks. The halo is built from the
   ranks' bounding boxes of their particles' motion over the step: each rank sends to every rank
   whose box its own primitives reach the owned particles and the triangles it owns (a triangle
   belongs to the owner of its lowest-numbered corner) that lie in that box, with their corners;
   a rank that owns a corner of a triangle has it already and is not sent it. Any pair a rank
   checks is then complete on it: a vertex or edge it owns lies in its box, so everything within
   reach of it does too. */
#include "self.h"
#include "parallel/parallel.h"

/* a triangle as sent: its corners' global indices */
typedef struct {
  PetscInt gid[3];
} TriangleItem;

/* Room for np particles, ntri triangles and nedge edges; the particles and triangles held are kept */
static PetscErrorCode Reserve(ClothSelf *self, PetscInt np, PetscInt ntri, PetscInt nedge)
{
  PetscFunctionBegin;
  if (np > self->ncap[0]) {
    ClothSelfParticle *p;
    PetscInt          *owner, *hits;
    PetscReal         *dx;
    PetscBool         *frozen;
    const PetscInt     cap = PetscMax(np, 2 * self->ncap[0]);

    PetscCall(PetscMalloc5(cap, &p, cap, &owner, 3 * cap, &dx, cap, &hits, cap, &frozen));
    if (self->np) {
      PetscCall(PetscArraycpy(p, self->p, self->np));
      PetscCall(PetscArraycpy(owner, self->owner_of, self->np));
    }
    PetscCall(PetscFree5(self->p, self->owner_of, self->dx, self->hits, self->frozen));
    self->p        = p;
    self->owner_of = owner;
    self->dx       = dx;
    self->hits     = hits;
    self->frozen   = frozen;
    self->ncap[0]  = cap;
  }
  if (ntri > self->ncap[1]) {
    PetscInt      *tri;
    const PetscInt cap = PetscMax(ntri, 2 * self->ncap[1]);

    PetscCall(PetscMalloc1(3 * cap, &tri));
    if (self->ntri) PetscCall(PetscArraycpy(tri, self->tri, 3 * self->ntri));
    PetscCall(PetscFree(self->tri));
    self->tri     = tri;
    self->ncap[1] = cap;
  }
  if (nedge > self->ncap[2]) {
    self->ncap[2] = PetscMax(nedge, 2 * self->ncap[2]);
    PetscCall(PetscFree(self->edge));
    PetscCall(PetscMalloc1(2 * self->ncap[2], &self->edge));
  }
  PetscFunctionReturn(0);
}

static PetscMPIInt OwnerOf(const ClothSelf *self, PetscMPIInt size, PetscInt gid)
{
  PetscMPIInt lo = 0, hi = size; /* ranges[lo] <= gid < ranges[hi] */

  while (hi - lo > 1) {
    const PetscMPIInt mid = (lo + hi) / 2;

    if (self->ranges[mid] <= gid) lo = mid;
    else hi = mid;
  }
  return lo;
}

/* the slot of global index gid, -1 if this rank does not see it */
static PetscErrorCode SlotOf(Cloth cloth, ClothSelf *self, PetscInt gid, PetscInt *slot)
{
  PetscFunctionBegin;
  if (gid >= cloth->layout.rstart && gid < cloth->layout.rstart + cloth->nlocal) *slot = gid - cloth->layout.rstart;
  else {
    PetscCall(PetscFindInt(gid, cloth->nghost, cloth->layout.ghosts, slot));
    if (*slot >= 0) *slot += cloth->nlocal;
    else PetscCall(PetscHMapIGet(self->halo, gid, slot));
  }
  PetscFunctionReturn(0);
}

static void SweptBox(const ClothSelfParticle *p, PetscReal reach, PetscReal box[6])
{
  for (PetscInt k = 0; k < 3; k++) {
    box[k]     = PetscMin(p->x0[k], p->x1[k]) - reach;
    box[k + 3] = PetscMax(p->x0[k], p->x1[k]) + reach;
  }
}

static PetscBool Overlap(const PetscReal a[6], const PetscReal b[6])
{
  for (PetscInt k = 0; k < 3; k++)
    if (a[k] > b[k + 3] || b[k] > a[k + 3]) return PETSC_FALSE;
  return PETSC_TRUE;
}

/* The triangles of the faces with an owned corner */
static PetscErrorCode LocalTriangles(Cloth cloth, ClothSelf *self)
{
  const PetscInt fs = cloth->layout.face_size;

  PetscFunctionBegin;
  self->ntri = 0;
  PetscCall(Reserve(self, 0, 2 * cloth->layout.nlfaces, 0));
  for (PetscInt f = 0; f < cloth->layout.nlfaces; f++) {
    const PetscInt *c = &cloth->layout.lfaces[fs * f];

    for (PetscInt t = 0; t < (fs == 4 && c[3] >= 0 ? 2 : 1); t++) {
      PetscInt *tri = &self->tri[3 * self->ntri++];

      tri[0] = c[0];
      tri[1] = c[t + 1];
      tri[2] = c[t + 2];
    }
  }
  self->ntri_local = self->ntri;
  PetscFunctionReturn(0);
}

/* The halo: boxes all round, then the owned particles and owned triangles each other rank's box
   holds, with their corners */
static PetscErrorCode Halo(Cloth cloth, ClothSelf *self, PetscReal reach)
{
  MPI_Comm           comm = PetscObjectComm((PetscObject)cloth);
  PetscMPIInt        size, rank;
  PetscReal          mine[6], *boxes;
  ClothSelfParticle *psend, *pgot;
  TriangleItem      *tsend, *tgot;
  PetscMPIInt       *pdest, *tdest;
  PetscInt           np = 0, nt = 0, npgot, ntgot, cap;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  for (PetscInt k = 0; k < 3; k++) {
    mine[k]     = PETSC_MAX_REAL;
    mine[k + 3] = -PETSC_MAX_REAL;
  }
  for (PetscInt s = 0; s < self->nlocal; s++) {
    PetscReal b[6];

    SweptBox(&self->p[s], reach, b);
    for (PetscInt k = 0; k < 3; k++) {
      mine[k]     = PetscMin(mine[k], b[k]);
      mine[k + 3] = PetscMax(mine[k + 3], b[k + 3]);
    }
  }
  PetscCall(PetscMalloc1(6 * size, &boxes));
  PetscCallMPI(MPI_Allgather(mine, 6, MPIU_REAL, boxes, 6, MPIU_REAL, comm));

  /* at most every owned particle and every triangle (with 3 corners) to every rank */
  cap = 0;
  for (PetscMPIInt r = 0; r < size; r++)
    if (r != rank && Overlap(mine, &boxes[6 * r])) cap++;
  PetscCall(PetscMalloc4(cap * (self->nowned + 3 * self->ntri) + 1, &psend, cap * (self->nowned + 3 * self->ntri) + 1, &pdest, cap * self->ntri + 1, &tsend,
                         cap * self->ntri + 1, &tdest));
  for (PetscMPIInt r = 0; r < size; r++) {
    const PetscReal *box = &boxes[6 * r];

    if (r == rank || !Overlap(mine, box)) continue;
    for (PetscInt s = 0; s < self->nowned; s++) {
      PetscReal b[6];

      SweptBox(&self->p[s], 0, b);
      if (!Overlap(b, box)) continue;
      psend[np]   = self->p[s];
      pdest[np++] = r;
    }
    for (PetscInt t = 0; t < self->ntri; t++) {
      const PetscInt *c      = &self->tri[3 * t];
      PetscInt        lowest = c[0];
      PetscReal       b[6], bc[6];
      PetscBool       theirs = PETSC_FALSE;

      for (PetscInt k = 1; k < 3; k++)
        if (self->p[c[k]].gid < self->p[lowest].gid) lowest = c[k];
      if (lowest >= self->nowned) continue; /* another rank's triangle */
      SweptBox(&self->p[c[0]], 0, b);
      for (PetscInt k = 0; k < 3; k++) {
        SweptBox(&self->p[c[k]], 0, bc);
        for (PetscInt m = 0; m < 3; m++) {
          b[m]     = PetscMin(b[m], bc[m]);
          b[m + 3] = PetscMax(b[m + 3], bc[m + 3]);
        }
        theirs = (PetscBool)(theirs || self->owner_of[c[k]] == r);
      }
      if (theirs || !Overlap(b, box)) continue;
      for (PetscInt k = 0; k < 3; k++) {
        tsend[nt].gid[k] = self->p[c[k]].gid;
        psend[np]        = self->p[c[k]];
        pdest[np++]      = r;
      }
      tdest[nt++] = r;
    }
  }
  PetscCall(PetscFree(boxes));
  PetscCall(ClothExchange(comm, np, pdest, sizeof(ClothSelfParticle), psend, &npgot, &pgot));
  PetscCall(ClothExchange(comm, nt, tdest, sizeof(TriangleItem), tsend, &ntgot, &tgot));
  PetscCall(PetscFree4(psend, pdest, tsend, tdest));

  /* the particles this rank does not see yet, each once */
  PetscCall(PetscHMapIClear(self->halo));
  PetscCall(Reserve(self, self->np + npgot, 0, 0));
  for (PetscInt k = 0; k < npgot; k++) {
    PetscInt slot;

    PetscCall(SlotOf(cloth, self, pgot[k].gid, &slot));
    if (slot >= 0) continue;
    PetscCall(PetscHMapISet(self->halo, pgot[k].gid, self->np));
    self->owner_of[self->np] = OwnerOf(self, size, pgot[k].gid);
    self->p[self->np++]      = pgot[k];
  }
  PetscCall(Reserve(self, 0, self->ntri + ntgot, 0));
  for (PetscInt k = 0; k < ntgot; k++) {
    PetscInt *tri = &self->tri[3 * self->ntri++];

    for (PetscInt c = 0; c < 3; c++) {
      PetscCall(SlotOf(cloth, self, tgot[k].gid[c], &tri[c]));
      PetscCheck(tri[c] >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Self-collision halo: a triangle came without its corner %" PetscInt_FMT, tgot[k].gid[c]);
    }
  }
  PetscCall(PetscFree(pgot));
  PetscCall(PetscFree(tgot));
  PetscFunctionReturn(0);
}

typedef struct {
  PetscInt g[2], s[2]; /* global indices, lower first, and their slots */
} EdgeKey;

static int CompareEdges(const void *a, const void *b)
{
  const EdgeKey *x = (const EdgeKey *)a, *y = (const EdgeKey *)b;

  if (x->g[0] != y->g[0]) return x->g[0] < y->g[0] ? -1 : 1;
  if (x->g[1] != y->g[1]) return x->g[1] < y->g[1] ? -1 : 1;
  return 0;
}

/* The edges of triangles t0 .. t1 - 1 as keys, sorted and each once: *n of them in *keys */
static PetscErrorCode EdgeKeys(const ClothSelf *self, PetscInt t0, PetscInt t1, EdgeKey **keys, PetscInt *n)
{
  PetscInt m = 0;

  PetscFunctionBegin;
  PetscCall(PetscMalloc1(3 * (t1 - t0) + 1, keys));
  for (PetscInt t = t0; t < t1; t++)
    for (PetscInt k = 0; k < 3; k++) {
      const PetscInt a = self->tri[3 * t + k], b = self->tri[3 * t + (k + 1) % 3];
      const PetscInt lo = self->p[a].gid < self->p[b].gid ? a : b, hi = lo == a ? b : a;
      EdgeKey       *key = &(*keys)[m++];

      key->g[0] = self->p[lo].gid;
      key->g[1] = self->p[hi].gid;
      key->s[0] = lo;
      key->s[1] = hi;
    }
  qsort(*keys, (size_t)m, sizeof(EdgeKey), CompareEdges);
  *n = 0;
  for (PetscInt k = 0; k < m; k++)
    if (!*n || CompareEdges(&(*keys)[k], &(*keys)[*n - 1])) (*keys)[(*n)++] = (*keys)[k];
  PetscFunctionReturn(0);
}

/* The triangles' edges, each once, lower global index first, in global order (the order that
   decides which of two edges owns their pair, on every rank alike). The local triangles' edges
   change only with the partition: they are kept, and merged with the halo's. */
static PetscErrorCode Edges(Cloth cloth, ClothSelf *self)
{
  EdgeKey *halo;
  PetscInt nhalo, i = 0, j = 0;

  PetscFunctionBegin;
  if (!self->local_edges || self->edges_layout != cloth->layout.rebalances || self->edges_nlocal != cloth->nlocal) {
    PetscCall(PetscFree(self->local_edges));
    PetscCall(EdgeKeys(self, 0, self->ntri_local, (EdgeKey **)&self->local_edges, &self->nlocal_edges));
    self->edges_layout = cloth->layout.rebalances;
    self->edges_nlocal = cloth->nlocal;
  }
  PetscCall(EdgeKeys(self, self->ntri_local, self->ntri, &halo, &nhalo));
  PetscCall(Reserve(self, 0, 0, self->nlocal_edges + nhalo));
  self->nedge = 0;
  while (i < self->nlocal_edges || j < nhalo) {
    const EdgeKey *local = (const EdgeKey *)self->local_edges;
    const int      c     = i == self->nlocal_edges ? 1 : j == nhalo ? -1 : CompareEdges(&local[i], &halo[j]);
    const EdgeKey *next  = c <= 0 ? &local[i] : &halo[j];

    self->edge[2 * self->nedge]     = next->s[0];
    self->edge[2 * self->nedge + 1] = next->s[1];
    self->nedge++;
    if (c <= 0) i++;
    if (c >= 0) j++;
  }
  PetscCall(PetscFree(halo));
  PetscFunctionReturn(0);
}

/* An edge belongs to the owner of its lower-numbered end (its first slot) */
PetscBool ClothSelfOwnsEdge(const ClothSelf *self, PetscInt e)
{
  return (PetscBool)(self->edge[2 * e] < self->nowned);
}

/*
  ClothSelfWorldBuild - what this rank sees this round: x0 and x1 are the start and current end
  positions of its owned particles and ghosts (local form, 3 each). Collective.
*/
PetscErrorCode ClothSelfWorldBuild(Cloth cloth, ClothSelf *self, const PetscReal *x0, const PetscReal *x1)
{
  MPI_Comm        comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt  nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscMPIInt     size, rank;
  const PetscInt *ranges;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(self->event_halo, cloth, 0, 0, 0));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (!self->halo) PetscCall(PetscHMapICreate(&self->halo));
  if (!self->ranges) PetscCall(PetscMalloc1(size + 1, &self->ranges));
  PetscCall(VecGetOwnershipRanges(cloth->X, &ranges)); /* of scalars: 3 per particle */
  for (PetscMPIInt r = 0; r <= size; r++) self->ranges[r] = ranges[r] / 3;
  self->np = self->ntri = 0;
  PetscCall(Reserve(self, nt, 0, 0));
  self->nowned = nl;
  self->nlocal = self->np = nt;
  for (PetscInt s = 0; s < nt; s++) {
    ClothSelfParticle *p = &self->p[s];

    p->gid            = s < nl ? cloth->layout.rstart + s : cloth->layout.ghosts[s - nl];
    p->invmass        = cloth->pinned[s] ? 0 : 1 / cloth->mass[s];
    self->owner_of[s] = s < nl ? rank : OwnerOf(self, size, p->gid);
    for (PetscInt k = 0; k < 3; k++) {
      p->x0[k] = x0[3 * s + k];
      p->x1[k] = x1[3 * s + k];
    }
  }
  PetscCall(LocalTriangles(cloth, self));
  if (size > 1) PetscCall(Halo(cloth, self, PetscMax(self->thickness, self->eta)));
  PetscCall(Edges(cloth, self));
  PetscCall(PetscLogEventEnd(self->event_halo, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSelfWorldDestroy(ClothSelf *self)
{
  PetscFunctionBegin;
  PetscCall(PetscFree5(self->p, self->owner_of, self->dx, self->hits, self->frozen));
  PetscCall(PetscFree(self->tri));
  PetscCall(PetscFree(self->edge));
  PetscCall(PetscFree(self->local_edges));
  PetscCall(PetscFree(self->ranges));
  PetscCall(PetscFree(self->x0));
  PetscCall(PetscFree3(self->force, self->jacobian, self->near));
  if (self->halo) PetscCall(PetscHMapIDestroy(&self->halo));
  PetscCall(PetscFree(self->candidates[0]));
  PetscCall(PetscFree(self->candidates[1]));
  PetscCall(ClothSelfHashDestroy(&self->tri_hash));
  PetscCall(ClothSelfHashDestroy(&self->edge_hash));
  self->ncap[0] = self->ncap[1] = self->ncap[2] = 0;
  PetscFunctionReturn(0);
}
