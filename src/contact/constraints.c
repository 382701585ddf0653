/* -hc_contact solve: contact with the colliders inside the implicit solve (Baraff and Witkin's
   constrained step). When a step would take some particle of the system deeper into a collider
   than -hc_contact_depth times its shortest spring, every particle whose end position
   x + h (v + dv) would be inside one is constrained, and the step is solved again with its
   velocity change filtered, dv = S y + z, S z = 0, where
     sliding: S = I - n n^T, z = n (u - v.n): the velocity along the surface's normal n (at the
              step's start) is prescribed, u = -max(d, 0)/h, so that it lands on the tangent plane
              the distance d away instead of going through; along the plane it is free;
     sticking: S = 0, z = u n - v: it lands there and stops, when Coulomb's cone holds it (its
              tangential speed at most mu times the normal speed the contact takes away).
   The filtered system (S A S + m (I - S)) dv = S (b - A z) + m z is symmetric positive definite
   like A, so the same KSP solves it; the particle's mass m keeps the prescribed rows on the scale
   of the others (momentum), so that -ksp_rtol means what it means without contact. The cloth
   around the particle sees the contact in the same solve, where a projection after the step
   (-hc_contact project, shallow steps, and the particles the system does not hold) stretches it
   and gains energy when the step is large (docs/stability.md).

   Constraints only get added within a step (up to CONTACT_ROUNDS solves, step.c), never released: a
   particle held for one step is released by the next step's fresh start. After the step a held
   particle is on its plane and loses its velocity into it (inelastic); a sliding one's tangential
   speed drops by mu times the normal speed taken away (kinetic friction), as a change of velocity
   only: moving it back as well would stretch the cloth the solve has just balanced. */
#include "contact.h"
#include "effects/effect.h"
#include "split/split.h"
#include "parallel/parallel.h"

PetscErrorCode ClothContactCreate(ClothContact *contact)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(contact));
  (*contact)->solve = PETSC_TRUE;
  (*contact)->depth = 0.1;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothContactSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  const char *const modes[] = {"project", "solve"};
  PetscInt          mode    = cloth->contact->solve;

  PetscFunctionBegin;
  PetscCall(
    ClothOptionsEList(PetscOptionsObject, "-hc_contact",
                      "Colliders with implicit or hybrid: solve (particles the step would take inside are held on the surface within the implicit solve) or project (pushed out after the step)",
                      modes, 2, &mode, NULL));
  cloth->contact->solve = (PetscBool)mode;
  PetscCall(
    ClothOptionsReal(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_contact_depth",
                     "With -hc_contact solve: solve the step again with its contacts only when a particle would end deeper inside a collider than this fraction of its shortest spring (0: whenever one enters)",
                     CLOTH_NONNEGATIVE, &cloth->contact->depth, NULL));
  PetscFunctionReturn(0);
}

/* The held particles' kinds, for the projection after the step (NULL: none held) */
const ClothContactKind *ClothContactHeld(Cloth cloth)
{
  return cloth->contact->kind;
}

PetscErrorCode ClothContactSetUp(Cloth cloth)
{
  const PetscInt nt = cloth->nlocal + cloth->nghost;
  PetscBool      colliders;

  PetscFunctionBegin;
  PetscCall(ClothEffectsHaveColliders(cloth, &colliders));
  if (!colliders || !cloth->contact->solve || !ClothHasSystem(cloth)) PetscFunctionReturn(0);
  PetscCall(PetscCalloc5(nt, &cloth->contact->kind, 3 * nt, &cloth->contact->normal, 3 * nt, &cloth->contact->dv, cloth->nlocal, &cloth->contact->removed,
                         cloth->nlocal, &cloth->contact->friction));
  /* each owned particle's shortest spring: the scale of a deep penetration */
  PetscCall(PetscMalloc1(cloth->nlocal, &cloth->contact->spacing));
  for (PetscInt l = 0; l < cloth->nlocal; l++) cloth->contact->spacing[l] = PETSC_MAX_REAL;
  for (PetscInt s = 0; s < cloth->springs.n; s++)
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e];

      if (p < cloth->nlocal) cloth->contact->spacing[p] = PetscMin(cloth->contact->spacing[p], cloth->springs.rest[s]);
    }
  PetscFunctionReturn(0);
}

/* What ClothContactSetUp made for the particles a rank holds; the options stay */
PetscErrorCode ClothContactTearDown(Cloth cloth)
{
  ClothContact c = cloth->contact;

  PetscFunctionBegin;
  PetscCall(PetscFree5(c->kind, c->normal, c->dv, c->removed, c->friction));
  PetscCall(PetscFree(c->spacing));
  c->n = 0;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothContactDestroy(Cloth cloth)
{
  PetscFunctionBegin;
  if (!cloth->contact) PetscFunctionReturn(0);
  PetscCall(ClothContactTearDown(cloth));
  PetscCall(PetscFree(cloth->contact));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothContactReset(Cloth cloth)
{
  const PetscInt nt = cloth->nlocal + cloth->nghost;

  PetscFunctionBegin;
  cloth->contact->n = 0;
  if (!cloth->contact->kind) PetscFunctionReturn(0);
  PetscCall(PetscArrayzero(cloth->contact->kind, nt));
  PetscFunctionReturn(0);
}

/* S of particle l: I free, I - n n^T sliding, 0 sticking */
static inline void Filter(Cloth cloth, PetscInt l, PetscReal S[9])
{
  const ClothContactKind kind = cloth->contact->kind[l];
  const PetscReal       *n    = &cloth->contact->normal[3 * l];

  for (PetscInt i = 0; i < 3; i++)
    for (PetscInt j = 0; j < 3; j++) S[3 * i + j] = kind == CLOTH_CONTACT_FREE ? (i == j) : kind == CLOTH_CONTACT_SLIDING ? (i == j) - n[i] * n[j] : 0;
}

/* The clearance of particle l's end position x + h (v + dv) and the collider's normal and friction there */
static inline void EndClearance(Cloth cloth, const PetscScalar *x, const PetscScalar *v, const PetscScalar *dv, PetscInt l, PetscReal *d, PetscReal n[3],
                                PetscReal *mu)
{
  PetscReal end[3];

  for (PetscInt k = 0; k < 3; k++) end[k] = x[3 * l + k] + cloth->dt * (v[3 * l + k] + dv[3 * l + k]);
  ClothEffectsClearance(cloth, end, d, n, mu);
}

/* Constrain the system's particles that the step DV takes into a collider; added: whether any
   rank constrained one (collective). The ghosts learn their owners' constraints. While the step has
   no constraint yet, it gets them only if some particle would go deeper than -hc_contact_depth
   times its shortest spring: a shallow step is left to the projection after it, which costs no
   second solve and gains no energy worth one (docs/effects.md). */
PetscErrorCode ClothContactDetect(Cloth cloth, Vec DV, PetscBool *added)
{
  const PetscInt     nl = cloth->nlocal, nt = nl + cloth->nghost;
  const PetscReal    h = cloth->dt;
  const PetscScalar *x, *v, *dv;
  PetscInt           found = 0, total, deep = 0, anydeep;
  PetscReal         *owned, *local;

  PetscFunctionBegin;
  *added = PETSC_FALSE;
  if (!cloth->contact->kind) PetscFunctionReturn(0);
  PetscCall(VecGetArrayRead(cloth->X, &x));
  PetscCall(VecGetArrayRead(cloth->V, &v));
  PetscCall(VecGetArrayRead(DV, &dv));
  if (!cloth->contact->n) {
    for (PetscInt l = 0; l < nl && !deep; l++) {
      PetscReal d, n[3], mu;

      if (cloth->split->row[l] < 0) continue;
      EndClearance(cloth, x, v, dv, l, &d, n, &mu);
      deep = -d > cloth->contact->depth * cloth->contact->spacing[l];
    }
    PetscCallMPI(MPIU_Allreduce(&deep, &anydeep, 1, MPIU_INT, MPI_MAX, PetscObjectComm((PetscObject)cloth)));
    if (!anydeep) {
      PetscCall(VecRestoreArrayRead(DV, &dv));
      PetscCall(VecRestoreArrayRead(cloth->V, &v));
      PetscCall(VecRestoreArrayRead(cloth->X, &x));
      PetscFunctionReturn(0);
    }
  }
  for (PetscInt l = 0; l < nl; l++) {
    PetscReal d, n[3], mu, d0, vn, vn_end = 0, vt_end[3], speed, land;

    if (cloth->split->row[l] < 0 || cloth->contact->kind[l]) continue;
    EndClearance(cloth, x, v, dv, l, &d, n, &mu);
    if (d >= 0) continue;
    /* the plane to land on: the surface's tangent plane at the start, pushed out by the thickness */
    ClothEffectsClearance(cloth, &x[3 * l], &d0, n, &mu);
    land = -PetscMax(d0, 0) / h;
    for (PetscInt k = 0; k < 3; k++) vn_end += n[k] * (v[3 * l + k] + dv[3 * l + k]);
    for (PetscInt k = 0; k < 3; k++) vt_end[k] = v[3 * l + k] + dv[3 * l + k] - vn_end * n[k];
    speed                       = PetscSqrtReal(vt_end[0] * vt_end[0] + vt_end[1] * vt_end[1] + vt_end[2] * vt_end[2]);
    cloth->contact->removed[l]  = PetscMax(-vn_end, 0); /* the landing speed too: it goes after the step */
    cloth->contact->friction[l] = mu;
    cloth->contact->kind[l]     = speed <= mu * cloth->contact->removed[l] ? CLOTH_CONTACT_STICKING : CLOTH_CONTACT_SLIDING;
    vn                          = n[0] * v[3 * l] + n[1] * v[3 * l + 1] + n[2] * v[3 * l + 2];
    for (PetscInt k = 0; k < 3; k++) {
      cloth->contact->normal[3 * l + k] = n[k];
      cloth->contact->dv[3 * l + k]     = cloth->contact->kind[l] == CLOTH_CONTACT_STICKING ? land * n[k] - v[3 * l + k] : (land - vn) * n[k];
    }
    found++;
  }
  PetscCall(VecRestoreArrayRead(DV, &dv));
  PetscCall(VecRestoreArrayRead(cloth->V, &v));
  PetscCall(VecRestoreArrayRead(cloth->X, &x));
  PetscCallMPI(MPIU_Allreduce(&found, &total, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  if (!total) PetscFunctionReturn(0);
  *added = PETSC_TRUE;
  cloth->contact->n += total;
  PetscCall(PetscMalloc2(nl, &owned, nt, &local));
  /* the kinds, then the normals' and prescribed parts' components, one exchange each */
  for (PetscInt l = 0; l < nl; l++) owned[l] = (PetscReal)cloth->contact->kind[l];
  PetscCall(ClothExchangeLabels(cloth, owned, local));
  for (PetscInt l = nl; l < nt; l++) cloth->contact->kind[l] = (ClothContactKind)local[l];
  for (PetscInt c = 1; c < 7; c++) {
    PetscReal *field = c < 4 ? cloth->contact->normal : cloth->contact->dv;
    PetscInt   comp  = (c - 1) % 3;

    for (PetscInt l = 0; l < nl; l++) owned[l] = field[3 * l + comp];
    PetscCall(ClothExchangeLabels(cloth, owned, local));
    for (PetscInt l = nl; l < nt; l++) field[3 * l + comp] = local[l];
  }
  PetscCall(PetscFree2(owned, local));
  PetscFunctionReturn(0);
}

/* B <- S_p B S_q, B column-major (B(i, j) = B[3 j + i]), S symmetric */
static void FilterBlock(const PetscReal Sp[9], const PetscReal Sq[9], PetscScalar B[9])
{
  PetscReal T[9];

  for (PetscInt i = 0; i < 3; i++)
    for (PetscInt j = 0; j < 3; j++) {
      T[3 * i + j] = 0;
      for (PetscInt k = 0; k < 3; k++) T[3 * i + j] += B[3 * k + i] * Sq[3 * k + j];
    }
  for (PetscInt i = 0; i < 3; i++)
    for (PetscInt j = 0; j < 3; j++) {
      PetscReal m = 0;

      for (PetscInt k = 0; k < 3; k++) m += Sp[3 * i + k] * T[3 * k + j];
      B[3 * j + i] = m;
    }
}

/* The assembled blocks (val, column-major, as Assemble lays them out) and right-hand side b of this
   rank's rows, filtered for the constraints, whose ghosts ClothContactDetect made current */
PetscErrorCode ClothContactFilter(Cloth cloth, const PetscInt blk_ptr[], const PetscInt slot[], PetscScalar *val, PetscScalar *b, PetscInt rstart)
{
  const PetscInt          nl   = cloth->nlocal;
  const PetscReal        *z    = cloth->contact->dv;
  const ClothContactKind *kind = cloth->contact->kind;
  PetscReal              *Az, Sp[9], Sq[9];

  PetscFunctionBegin;
  PetscCall(PetscCalloc1(3 * cloth->split->nrows_local, &Az));
  /* A z with the unfiltered blocks */
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt     r = cloth->split->row[l] - rstart;
    const PetscScalar *D;

    if (cloth->split->row[l] < 0 || !kind[l]) continue;
    D = &val[9 * blk_ptr[r]];
    for (PetscInt i = 0; i < 3; i++)
      for (PetscInt j = 0; j < 3; j++) Az[3 * r + i] += D[3 * j + i] * z[3 * l + j];
  }
  for (PetscInt s = 0; s < cloth->springs.n; s++)
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e], q = cloth->springs.ends[2 * s + 1 - e], offd = slot[4 * s + 2 * e + 1];

      if (offd < 0 || !kind[q]) continue;
      for (PetscInt i = 0; i < 3; i++)
        for (PetscInt j = 0; j < 3; j++) Az[3 * (cloth->split->row[p] - rstart) + i] += val[9 * offd + 3 * j + i] * z[3 * q + j];
    }
  /* b <- S (b - A z) + m z */
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt r = cloth->split->row[l] - rstart;
    PetscReal      rhs[3];

    if (cloth->split->row[l] < 0) continue;
    for (PetscInt k = 0; k < 3; k++) rhs[k] = b[3 * r + k] - Az[3 * r + k];
    if (kind[l]) {
      Filter(cloth, l, Sp);
      for (PetscInt i = 0; i < 3; i++) b[3 * r + i] = Sp[3 * i] * rhs[0] + Sp[3 * i + 1] * rhs[1] + Sp[3 * i + 2] * rhs[2] + cloth->mass[l] * z[3 * l + i];
    } else
      for (PetscInt k = 0; k < 3; k++) b[3 * r + k] = rhs[k];
  }
  PetscCall(PetscFree(Az));
  /* A <- S A S + m (I - S): the off-diagonal blocks of each spring, then the diagonal ones */
  for (PetscInt s = 0; s < cloth->springs.n; s++)
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e], q = cloth->springs.ends[2 * s + 1 - e], offd = slot[4 * s + 2 * e + 1];

      if (offd < 0 || (!kind[p] && !kind[q])) continue;
      Filter(cloth, p, Sp);
      Filter(cloth, q, Sq);
      FilterBlock(Sp, Sq, &val[9 * offd]);
    }
  for (PetscInt l = 0; l < nl; l++) {
    PetscScalar *D;

    if (cloth->split->row[l] < 0 || !kind[l]) continue;
    D = &val[9 * blk_ptr[cloth->split->row[l] - rstart]];
    Filter(cloth, l, Sp);
    FilterBlock(Sp, Sp, D);
    for (PetscInt i = 0; i < 3; i++)
      for (PetscInt j = 0; j < 3; j++) D[3 * j + i] += cloth->mass[l] * ((i == j) - Sp[3 * i + j]);
  }
  PetscFunctionReturn(0);
}

/* A residual r of particle l without the components its constraint prescribes (what is left is
   the contact's force, not an error) */
void ClothContactProject(Cloth cloth, PetscInt l, PetscReal r[3])
{
  PetscReal S[9], t[3];

  if (!cloth->contact->kind || !cloth->contact->kind[l]) return;
  Filter(cloth, l, S);
  for (PetscInt i = 0; i < 3; i++) t[i] = S[3 * i] * r[0] + S[3 * i + 1] * r[1] + S[3 * i + 2] * r[2];
  for (PetscInt i = 0; i < 3; i++) r[i] = t[i];
}

/* After the update: the constrained particles are on their planes, and lose the velocity into them
   (an inelastic contact); the sliding ones' tangential velocity gets kinetic friction */
PetscErrorCode ClothContactFriction(Cloth cloth, PetscScalar *v)
{
  PetscFunctionBegin;
  if (!cloth->contact->n) PetscFunctionReturn(0);
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    const PetscReal *n    = &cloth->contact->normal[3 * l];
    const PetscReal  drop = cloth->contact->friction[l] * cloth->contact->removed[l];
    PetscReal        vn, vt[3], speed;

    if (cloth->pinned[l] || !cloth->contact->kind[l]) continue;
    vn = v[3 * l] * n[0] + v[3 * l + 1] * n[1] + v[3 * l + 2] * n[2];
    for (PetscInt k = 0; k < 3; k++) vt[k] = v[3 * l + k] - vn * n[k];
    speed = PetscSqrtReal(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]);
    for (PetscInt k = 0; k < 3; k++) {
      if (vn < 0) v[3 * l + k] -= vn * n[k];
      if (cloth->contact->kind[l] == CLOTH_CONTACT_SLIDING) v[3 * l + k] -= speed > drop ? vt[k] * drop / speed : vt[k];
    }
  }
  PetscFunctionReturn(0);
}

/* dv <- S dv + z on the constrained particles: the KSP meets the prescribed components only to its
   tolerance, and a particle that is to land on the plane should land on it */
PetscErrorCode ClothContactEnforce(Cloth cloth, Vec DV)
{
  PetscScalar *dv;

  PetscFunctionBegin;
  if (!cloth->contact->n) PetscFunctionReturn(0);
  PetscCall(VecGetArray(DV, &dv));
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    PetscReal S[9], t[3];

    if (cloth->split->row[l] < 0 || !cloth->contact->kind[l]) continue;
    Filter(cloth, l, S);
    for (PetscInt i = 0; i < 3; i++) t[i] = S[3 * i] * dv[3 * l] + S[3 * i + 1] * dv[3 * l + 1] + S[3 * i + 2] * dv[3 * l + 2] + cloth->contact->dv[3 * l + i];
    for (PetscInt i = 0; i < 3; i++) dv[3 * l + i] = t[i];
  }
  PetscCall(VecRestoreArray(DV, &dv));
  PetscFunctionReturn(0);
}
