/* The response to self-contact after a step (self.h), in three stages, each a loop over the
   pairs a rank owns (vertex-triangle, and edge-edge with the lower edge its own):

   1. Repulsion (Bridson et al. 2002, section 7.2): a pair closer than the thickness at the step's
      start loses its approach along the normal (an inelastic impulse), then a spring of
      -hc_self_stiffness pushes it apart, by no more than a tenth of its overlap (thickness minus
      distance) per step; Coulomb friction takes off tangential motion in proportion
      (-hc_self_friction). Repeated at the corrected end, -hc_self_repulsion_passes times at most.
   2. Impacts: the continuous check (ccd.c) of each pair's straight motion from x0 to x1; a pair
      that comes within eta gets the impulse that stops its approach, leaving it 2 eta apart
      along the contact's normal. Up to -hc_self_rounds rounds.
   3. The fail-safe, for what still collides: the free particles of every colliding pair stay
      where the step started, at rest (or, in a pair with pins, move as its pins do); repeated
      until nothing collides. The start was free of crossings, and a pair whose particles all
      stay has no motion to cross with, so this ends, unless pinned particles drive the cloth
      through itself (the step stops with an error that says so).

   Each correction is a change of a particle's end position dx, with v changed by dx / h, split
   over the pair by the particles' inverse masses (pins take none). A particle's corrections from
   several pairs are averaged (a Jacobi iteration): the result does not depend on the order of
   the pairs, nor, beyond round-off, on the partition.

   Before the step, ClothSelfRepulsionForce (at the end of this file) gives the same pairs' spring
   as a force with its Jacobian for the implicit rows (-hc_self_implicit). */
#include "self.h"
#include "parallel/parallel.h"

/* fail-safe passes in a row that keep no new particle before the step stops */
#define SELF_STALLED_PASSES 8

typedef enum {
  STAGE_REPULSION,
  STAGE_IMPACT,
  STAGE_FREEZE
} Stage;

/* a correction for a particle another rank owns */
typedef struct {
  PetscInt  gid, hits, frozen;
  PetscReal dx[3];
} Correction;

static void Points(const ClothSelf *self, const PetscInt s[4], PetscReal x0[4][3], PetscReal x1[4][3])
{
  for (PetscInt k = 0; k < 4; k++)
    for (PetscInt c = 0; c < 3; c++) {
      x0[k][c] = self->p[s[k]].x0[c];
      x1[k][c] = self->p[s[k]].x1[c];
    }
}

/* dr: the change of the pair's relative end position sum_k w_k x1_k, split over its particles */
static void Correct(ClothSelf *self, const PetscInt s[4], const PetscReal w[4], PetscReal S, const PetscReal dr[3])
{
  for (PetscInt k = 0; k < 4; k++) {
    const ClothSelfParticle *p = &self->p[s[k]];

    if (p->invmass == 0) continue;
    for (PetscInt c = 0; c < 3; c++) self->dx[3 * s[k] + c] += w[k] * p->invmass / S * dr[c];
    self->hits[s[k]]++;
  }
}

/* One pair of the stage: whether it needs a response, and the response */
static PetscBool Pair(ClothSelf *self, Stage stage, PetscReal h, const PetscInt s[4], PetscBool vertex_face)
{
  PetscReal x0[4][3], x1[4][3], S = 0, un = 0, u[3] = {0, 0, 0}, dr[3];

  Points(self, s, x0, x1);
  for (PetscInt k = 0; k < 4; k++)
    if (self->p[s[k]].invmass > 0) break;
    else if (k == 3) return PETSC_FALSE; /* all pinned: nothing to move */
  if (stage == STAGE_REPULSION) {
    PetscReal w[4], n[3], d, push, ut[3], tlen = 0, slip;

    d = vertex_face ? ClothSelfVertexFaceDistance(x0, w, n) : ClothSelfEdgeEdgeDistance(x0, w, n);
    if (d >= self->thickness) return PETSC_FALSE;
    for (PetscInt k = 0; k < 4; k++) {
      S += w[k] * w[k] * self->p[s[k]].invmass;
      for (PetscInt c = 0; c < 3; c++) u[c] += w[k] * (x1[k][c] - x0[k][c]);
    }
    if (S == 0) return PETSC_FALSE;
    for (PetscInt c = 0; c < 3; c++) un += n[c] * u[c];
    /* the approach taken away, then the spring's push on the overlap (thickness - d) over the
       step, until the pair separates at a tenth of the overlap per step (Bridson et al.'s cap) */
    push = PetscMax(0, -un) + PetscMin(h * h * self->stiffness * (self->thickness - d) * S, PetscMax(0, 0.1 * (self->thickness - d) - PetscMax(un, 0)));
    for (PetscInt c = 0; c < 3; c++) {
      ut[c] = u[c] - un * n[c];
      tlen += ut[c] * ut[c];
    }
    tlen = PetscSqrtReal(tlen);
    slip = tlen > 0 ? PetscMin(self->friction * push, tlen) / tlen : 0;
    for (PetscInt c = 0; c < 3; c++) dr[c] = push * n[c] - slip * ut[c];
    Correct(self, s, w, S, dr);
    return PETSC_TRUE;
  } else {
    ClothSelfContact contact;
    PetscReal        r1 = 0;
    PetscBool        hit;

    hit = vertex_face ? ClothSelfVertexFaceCCD(x0, x1, self->eta, &contact) : ClothSelfEdgeEdgeCCD(x0, x1, self->eta, &contact);
    if (!hit) return PETSC_FALSE;
    if (stage == STAGE_FREEZE) {
      PetscReal follow[3] = {0, 0, 0};
      PetscInt  pins      = 0;

      /* the free particles stay, or move with the pair's pins (whose motion is prescribed) */
      for (PetscInt k = 0; k < 4; k++)
        if (self->p[s[k]].invmass == 0) {
          pins++;
          for (PetscInt c = 0; c < 3; c++) follow[c] += x1[k][c] - x0[k][c];
        }
      for (PetscInt k = 0; k < 4; k++) {
        if (self->p[s[k]].invmass == 0) continue;
        self->frozen[s[k]] = PETSC_TRUE;
        self->hits[s[k]]++;
        for (PetscInt c = 0; c < 3; c++) self->dx[3 * s[k] + c] += pins ? follow[c] / pins : 0;
      }
      return PETSC_TRUE;
    }
    for (PetscInt k = 0; k < 4; k++) {
      S += contact.w[k] * contact.w[k] * self->p[s[k]].invmass;
      for (PetscInt c = 0; c < 3; c++) r1 += contact.n[c] * contact.w[k] * x1[k][c];
    }
    if (S == 0) return PETSC_TRUE;
    /* end the step 2 eta apart along n */
    for (PetscInt c = 0; c < 3; c++) dr[c] = PetscMax(0, 2 * self->eta - r1) * contact.n[c];
    Correct(self, s, contact.w, S, dr);
    return PETSC_TRUE;
  }
}

/* The four slots of candidate c of a kind: vertex, then the triangle's corners (kind 0); the lower
   edge's ends, then the other's (kind 1) */
static inline void PairSlots(const ClothSelf *self, PetscInt kind, const PetscInt c[2], PetscInt s[4])
{
  const PetscInt *b = kind ? &self->edge[2 * c[1]] : &self->tri[3 * c[1]];

  if (kind) {
    s[0] = self->edge[2 * c[0]];
    s[1] = self->edge[2 * c[0] + 1];
    s[2] = b[0];
    s[3] = b[1];
  } else {
    s[0] = c[0];
    s[1] = b[0];
    s[2] = b[1];
    s[3] = b[2];
  }
}

/* Whether a pair can need a response at the current end positions: closer than the thickness at
   the start (repulsion), or not farther apart at the start than its particles move (with weights
   summing to 2 in magnitude, the distance changes by at most twice the largest motion, so a pair
   farther apart cannot meet in the step) */
static PetscBool Relevant(const ClothSelf *self, const PetscInt s[4], PetscBool vertex_face)
{
  PetscReal x0[4][3], x1[4][3], w[4], n[3], d, moved = 0;

  Points(self, s, x0, x1);
  for (PetscInt k = 0; k < 4; k++) moved = PetscMax(moved, PetscSqr(x1[k][0] - x0[k][0]) + PetscSqr(x1[k][1] - x0[k][1]) + PetscSqr(x1[k][2] - x0[k][2]));
  d = vertex_face ? ClothSelfVertexFaceDistance(x0, w, n) : ClothSelfEdgeEdgeDistance(x0, w, n);
  return (PetscBool)(d < self->thickness || d <= 2 * PetscSqrtReal(moved) + 2 * self->eta);
}

static void SweptBox(const ClothSelf *self, const PetscInt *s, PetscInt n, PetscReal reach, PetscReal box[6])
{
  for (PetscInt c = 0; c < 3; c++) {
    box[c]     = PETSC_MAX_REAL;
    box[c + 3] = -PETSC_MAX_REAL;
  }
  for (PetscInt k = 0; k < n; k++) {
    const ClothSelfParticle *p = &self->p[s[k]];

    for (PetscInt c = 0; c < 3; c++) {
      box[c]     = PetscMin(box[c], PetscMin(p->x0[c], p->x1[c]) - reach);
      box[c + 3] = PetscMax(box[c + 3], PetscMax(p->x0[c], p->x1[c]) + reach);
    }
  }
}

/* The broad phase: the pairs this rank owns whose swept boxes come within the reach (the larger of
   the thickness and eta, so one list serves every stage) and that are Relevant (the list is made
   again whenever the end positions change), from hashes of the triangles' and the
   edges' swept boxes in cells of the mean edge's box plus twice the reach. A vertex-triangle pair
   is its vertex's owner's; an edge-edge pair its lower edge's (the edges are in global order). */
static PetscErrorCode BuildCandidates(Cloth cloth, ClothSelf *self)
{
  const PetscReal reach = PetscMax(self->thickness, self->eta);
  PetscReal      *boxes, cell = 0;
  PetscInt        n[2] = {0, 0};

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(self->event_broad, cloth, 0, 0, 0));
  if (!self->tri_hash) { /* the pairs' order does not matter: their corrections are averaged */
    PetscCall(ClothSelfHashCreate(&self->tri_hash));
    PetscCall(ClothSelfHashCreate(&self->edge_hash));
    PetscCall(ClothSelfHashSetSorted(self->tri_hash, PETSC_FALSE));
    PetscCall(ClothSelfHashSetSorted(self->edge_hash, PETSC_FALSE));
  }
  PetscCall(PetscMalloc1(6 * PetscMax(self->ntri, self->nedge) + 6, &boxes));
  for (PetscInt e = 0; e < self->nedge; e++) {
    PetscReal extent = 0;

    SweptBox(self, &self->edge[2 * e], 2, 0, &boxes[6 * e]);
    for (PetscInt c = 0; c < 3; c++) extent = PetscMax(extent, boxes[6 * e + c + 3] - boxes[6 * e + c]);
    cell += extent;
  }
  cell = cell / PetscMax(1, self->nedge) + 2 * reach;
  PetscCall(ClothSelfHashBuild(self->edge_hash, self->nedge, boxes, cell));
  for (PetscInt t = 0; t < self->ntri; t++) SweptBox(self, &self->tri[3 * t], 3, 0, &boxes[6 * t]);
  PetscCall(ClothSelfHashBuild(self->tri_hash, self->ntri, boxes, cell));
  PetscCall(PetscFree(boxes));
  for (PetscInt kind = 0; kind < 2; kind++) {
    const PetscInt first = kind ? self->nedge : self->nowned;

    for (PetscInt a = 0; a < first; a++) {
      const PetscInt *ends = &self->edge[2 * a];
      PetscReal       box[6];
      PetscInt        m;
      const PetscInt *items;

      if (kind && !ClothSelfOwnsEdge(self, a)) continue;
      SweptBox(self, kind ? ends : &a, kind ? 2 : 1, reach, box);
      PetscCall(ClothSelfHashQuery(kind ? self->edge_hash : self->tri_hash, box, &m, &items));
      if (n[kind] + m > self->ncandidates[kind]) {
        PetscInt *grown;

        self->ncandidates[kind] = PetscMax(2 * self->ncandidates[kind], n[kind] + m + 1024);
        PetscCall(PetscMalloc1(2 * self->ncandidates[kind], &grown));
        PetscCall(PetscArraycpy(grown, self->candidates[kind], 2 * n[kind]));
        PetscCall(PetscFree(self->candidates[kind]));
        self->candidates[kind] = grown;
      }
      for (PetscInt k = 0; k < m; k++) {
        const PetscInt *b = kind ? &self->edge[2 * items[k]] : &self->tri[3 * items[k]];
        PetscInt        s[4];
        PetscBool       shared;

        if (kind) shared = (PetscBool)(items[k] <= a || ends[0] == b[0] || ends[0] == b[1] || ends[1] == b[0] || ends[1] == b[1]);
        else shared = (PetscBool)(a == b[0] || a == b[1] || a == b[2]);
        if (shared) continue;
        self->candidates[kind][2 * n[kind]]     = a;
        self->candidates[kind][2 * n[kind] + 1] = items[k];
        PairSlots(self, kind, &self->candidates[kind][2 * n[kind]], s);
        if (Relevant(self, s, (PetscBool)!kind)) n[kind]++;
      }
    }
  }
  self->ncandidate[0] = n[0];
  self->ncandidate[1] = n[1];
  PetscCall(PetscLogEventEnd(self->event_broad, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* Every candidate pair through the stage: *found the pairs that needed a response here */
static PetscErrorCode Detect(Cloth cloth, ClothSelf *self, Stage stage, PetscInt *found)
{
  const PetscReal h = cloth->dt;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(self->event_narrow, cloth, 0, 0, 0));
  *found = 0;
  PetscCall(PetscArrayzero(self->dx, 3 * self->np));
  PetscCall(PetscArrayzero(self->hits, self->np));
  PetscCall(PetscArrayzero(self->frozen, self->np));
  for (PetscInt kind = 0; kind < 2; kind++)
    for (PetscInt k = 0; k < self->ncandidate[kind]; k++) {
      PetscInt s[4];

      PairSlots(self, kind, &self->candidates[kind][2 * k], s);
      if (Pair(self, stage, h, s, (PetscBool)!kind)) (*found)++;
    }
  PetscCall(PetscLogEventEnd(self->event_narrow, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* The corrections to their owners, and applied there: X and V of the owned particles change */
static PetscErrorCode Apply(Cloth cloth, ClothSelf *self)
{
  MPI_Comm        comm = PetscObjectComm((PetscObject)cloth);
  const PetscReal h    = cloth->dt;
  Correction     *send, *got;
  PetscMPIInt    *dest;
  PetscInt        n = 0, ngot;
  PetscScalar    *x, *v;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(self->event_response, cloth, 0, 0, 0));
  PetscCall(PetscMalloc2(self->np - self->nowned + 1, &send, self->np - self->nowned + 1, &dest));
  for (PetscInt s = self->nowned; s < self->np; s++) {
    if (!self->hits[s] && !self->frozen[s]) continue;
    send[n].gid    = self->p[s].gid;
    send[n].hits   = self->hits[s];
    send[n].frozen = self->frozen[s];
    for (PetscInt c = 0; c < 3; c++) send[n].dx[c] = self->dx[3 * s + c];
    dest[n++] = (PetscMPIInt)self->owner_of[s];
  }
  PetscCall(ClothExchange(comm, n, dest, sizeof(Correction), send, &ngot, &got));
  PetscCall(PetscFree2(send, dest));
  for (PetscInt k = 0; k < ngot; k++) {
    const PetscInt s = got[k].gid - cloth->layout.rstart;

    PetscCheck(s >= 0 && s < self->nowned, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "Self-collision: a correction for particle %" PetscInt_FMT " came to a rank not owning it", got[k].gid);
    self->hits[s] += got[k].hits;
    self->frozen[s] = (PetscBool)(self->frozen[s] || got[k].frozen);
    for (PetscInt c = 0; c < 3; c++) self->dx[3 * s + c] += got[k].dx[c];
  }
  PetscCall(PetscFree(got));
  PetscCall(VecGetArray(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  for (PetscInt s = 0; s < self->nowned; s++) {
    if (self->frozen[s]) {
      for (PetscInt c = 0; c < 3; c++) {
        const PetscReal dx = self->dx[3 * s + c] / self->hits[s]; /* 0, or the pins' motion */

        x[3 * s + c] = self->x0[3 * s + c] + dx;
        v[3 * s + c] = dx / h;
      }
    } else if (self->hits[s]) {
      for (PetscInt c = 0; c < 3; c++) {
        const PetscReal dx = self->dx[3 * s + c] / self->hits[s];

        x[3 * s + c] += dx;
        v[3 * s + c] += dx / h;
      }
    }
  }
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscCall(PetscLogEventEnd(self->event_response, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* One stage's pass: the world at the current end positions, its pairs, and their corrections;
   *total the pairs found on all ranks */
static PetscErrorCode Pass(Cloth cloth, ClothSelf *self, Stage stage, PetscInt *total)
{
  Vec                Xl;
  const PetscScalar *x1;
  PetscInt           found;

  PetscFunctionBegin;
  if (!self->current) { /* the end moved since the last pass (or this is the step's first) */
    PetscCall(ClothGhostUpdate(cloth, cloth->X));
    PetscCall(VecGhostGetLocalForm(cloth->X, &Xl));
    PetscCall(VecGetArrayRead(Xl, &x1));
    PetscCall(ClothSelfWorldBuild(cloth, self, self->x0, x1));
    PetscCall(VecRestoreArrayRead(Xl, &x1));
    PetscCall(VecGhostRestoreLocalForm(cloth->X, &Xl));
    PetscCall(BuildCandidates(cloth, self));
    self->current = PETSC_TRUE;
  }
  PetscCall(Detect(cloth, self, stage, &found));
  PetscCallMPI(MPIU_Allreduce(&found, total, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  if (*total) {
    PetscCall(Apply(cloth, self));
    self->current = PETSC_FALSE;
  }
  PetscFunctionReturn(0);
}

/*
  ClothSelfRespond - corrects the step's end state (cloth->X, cloth->V) from its start
  (self->x0, owned and ghosts): repulsion, impact rounds, the fail-safe. Collective.
*/
PetscErrorCode ClothSelfRespond(Cloth cloth, ClothSelf *self)
{
  MPI_Comm   comm = PetscObjectComm((PetscObject)cloth);
  PetscInt   found, frozen = 0, stalled = 0;
  PetscBool *stays;

  PetscFunctionBegin;
  self->impacts = self->impact_rounds = self->frozen_particles = 0;
  self->current                                                = PETSC_FALSE;
  PetscCall(Pass(cloth, self, STAGE_REPULSION, &self->contacts));
  /* the averaged corrections undo a part of each pair's approach: passes again at the corrected end */
  found = self->contacts;
  for (PetscInt pass = 1; pass < self->repulsion_passes && found; pass++) PetscCall(Pass(cloth, self, STAGE_REPULSION, &found));
  for (PetscInt round = 0; round < self->rounds; round++) {
    PetscCall(Pass(cloth, self, STAGE_IMPACT, &found));
    if (!round) self->impacts = found;
    if (!found) break;
    self->impact_rounds++;
  }
  if (self->impact_rounds < self->rounds) PetscFunctionReturn(0);
  PetscCall(PetscCalloc1(self->nowned + 1, &stays));
  for (;;) {
    PetscInt mine = 0, now;

    PetscCall(Pass(cloth, self, STAGE_FREEZE, &found));
    if (!found) break;
    for (PetscInt s = 0; s < self->nowned; s++) {
      stays[s] = (PetscBool)(stays[s] || self->frozen[s]);
      mine += stays[s];
    }
    PetscCallMPI(MPIU_Allreduce(&mine, &now, 1, MPIU_INT, MPI_SUM, comm));
    /* passes that keep no new particle cannot end the crossing: pins drive it */
    stalled = now > frozen ? 0 : stalled + 1;
    if (stalled == SELF_STALLED_PASSES) PetscCall(PetscFree(stays));
    PetscCheck(stalled < SELF_STALLED_PASSES, comm, PETSC_ERR_NOT_CONVERGED,
               "Step %" PetscInt_FMT ": self-collision cannot keep %" PetscInt_FMT
               " pairs of faces from crossing: pinned particles (-hc_pins, -hc_pin_velocity, -hc_pin_motion) drive the cloth through itself",
               cloth->step + 1, found);
    frozen = now;
  }
  PetscCall(PetscFree(stays));
  self->frozen_particles = frozen;
  PetscFunctionReturn(0);
}

/* a force and its Jacobian block for a particle another rank owns */
typedef struct {
  PetscInt  gid;
  PetscReal f[3], J[9];
} ForceItem;

/*
  ClothSelfRepulsionForce - the repulsion as a force in the step (-hc_self_implicit): every pair
  closer than the thickness at the step's start (self->x0) pushes its particles apart with the
  spring f = k (thickness - d) n, shared by the weights (f_k = w_k f), and its Jacobian block
  d f_k / d x_k = -k w_k^2 n n^T at the start: self->force and self->jacobian of the owned
  particles, self->near marking those with a pair. The implicit rows take the block (the split
  makes those particles implicit), so the solve sees the repulsion with the springs; the pairs'
  geometry is the start's, as the paper's step linearises its springs there. Collective.
*/
PetscErrorCode ClothSelfRepulsionForce(Cloth cloth, ClothSelf *self)
{
  MPI_Comm       comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt nl   = cloth->nlocal;
  PetscReal     *f, *J;
  PetscBool     *touched;
  ForceItem     *send, *got;
  PetscMPIInt   *dest;
  PetscInt       n = 0, ngot;

  PetscFunctionBegin;
  if (nl > self->nforce) {
    PetscCall(PetscFree3(self->force, self->jacobian, self->near));
    PetscCall(PetscMalloc3(3 * nl, &self->force, 9 * nl, &self->jacobian, nl, &self->near));
    self->nforce = nl;
  }
  PetscCall(ClothSelfWorldBuild(cloth, self, self->x0, self->x0)); /* no motion: the start's pairs */
  PetscCall(BuildCandidates(cloth, self));
  self->current = PETSC_FALSE; /* the stages after the step see other end positions */
  PetscCall(PetscLogEventBegin(self->event_response, cloth, 0, 0, 0));
  PetscCall(PetscCalloc3(3 * self->np, &f, 9 * self->np, &J, self->np, &touched));
  for (PetscInt kind = 0; kind < 2; kind++)
    for (PetscInt k = 0; k < self->ncandidate[kind]; k++) {
      PetscInt  s[4];
      PetscReal x0[4][3], x1[4][3], w[4], nrm[3], d, force;

      PairSlots(self, kind, &self->candidates[kind][2 * k], s);
      Points(self, s, x0, x1);
      d = kind ? ClothSelfEdgeEdgeDistance(x0, w, nrm) : ClothSelfVertexFaceDistance(x0, w, nrm);
      if (d >= self->thickness) continue;
      force = self->stiffness * (self->thickness - d);
      for (PetscInt m = 0; m < 4; m++) {
        if (self->p[s[m]].invmass == 0) continue;
        touched[s[m]] = PETSC_TRUE;
        for (PetscInt i = 0; i < 3; i++) {
          f[3 * s[m] + i] += w[m] * force * nrm[i];
          for (PetscInt j = 0; j < 3; j++) J[9 * s[m] + 3 * i + j] -= self->stiffness * w[m] * w[m] * nrm[i] * nrm[j];
        }
      }
    }
  /* the other ranks' particles' shares to their owners */
  PetscCall(PetscMalloc2(self->np - self->nowned + 1, &send, self->np - self->nowned + 1, &dest));
  for (PetscInt s = self->nowned; s < self->np; s++) {
    if (!touched[s]) continue;
    send[n].gid = self->p[s].gid;
    PetscCall(PetscArraycpy(send[n].f, &f[3 * s], 3));
    PetscCall(PetscArraycpy(send[n].J, &J[9 * s], 9));
    dest[n++] = (PetscMPIInt)self->owner_of[s];
  }
  PetscCall(ClothExchange(comm, n, dest, sizeof(ForceItem), send, &ngot, &got));
  PetscCall(PetscFree2(send, dest));
  PetscCall(PetscArraycpy(self->near, touched, nl)); /* the owned slots come first */
  PetscCall(PetscArraycpy(self->force, f, 3 * nl));
  PetscCall(PetscArraycpy(self->jacobian, J, 9 * nl));
  for (PetscInt k = 0; k < ngot; k++) {
    const PetscInt s = got[k].gid - cloth->layout.rstart;

    self->near[s] = PETSC_TRUE;
    for (PetscInt i = 0; i < 3; i++) self->force[3 * s + i] += got[k].f[i];
    for (PetscInt i = 0; i < 9; i++) self->jacobian[9 * s + i] += got[k].J[i];
  }
  PetscCall(PetscFree(got));
  PetscCall(PetscFree3(f, J, touched));
  PetscCall(PetscLogEventEnd(self->event_response, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}
