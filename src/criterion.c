/* The paper's locally adaptive criterion (eq. 7) and the independent subregions.

   Rule, per particle i and spring family F (structural, shear, bending):
     k_F(i)  = the largest current tangent stiffness of the family-F springs at i (k when
               stretched, kc for a compressed structural spring),
     kd_F(i) = the largest damping coefficient of those springs,
     kappa_F(i) = (h / m_i) (k_F(i) h + 2 kd_F(i)).
   i passes F when kappa_F(i) <= threshold (a family with no spring at i passes; a pinned particle
   passes everything, it does not move). A spring of family F is explicit when both its ends pass
   F, implicit otherwise, so the matrix stays symmetric. `explicit` makes every spring explicit,
   `implicit` every spring implicit. */
#include "clothimpl.h"

static PetscErrorCode AllSprings(Cloth cloth, PetscBool implicit)
{
  PetscFunctionBegin;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    cloth->springs.implicit[s] = (PetscBool)(implicit && !(cloth->pinned[a] && cloth->pinned[b]));
  }
  PetscFunctionReturn(0);
}

/* k_F and kd_F of every owned particle and family (the rule above), CLOTH_NUM_FAMILIES each,
   from the current positions (their ghosts must be current) */
PetscErrorCode ClothFamilyStiffness(Cloth cloth, PetscReal kmax[], PetscReal kdmax[])
{
  const PetscInt     nl = cloth->nlocal;
  Vec                Xl;
  const PetscScalar *x;

  PetscFunctionBegin;
  PetscCall(PetscArrayzero(kmax, CLOTH_NUM_FAMILIES * nl));
  PetscCall(PetscArrayzero(kdmax, CLOTH_NUM_FAMILIES * nl));
  PetscCall(VecGhostGetLocalForm(cloth->X, &Xl));
  PetscCall(VecGetArrayRead(Xl, &x));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt             a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];
    const ClothSpringFamily    fam = cloth->springs.family[s];
    const ClothSpringMaterial *mat = ClothSpringMaterialOf(cloth, s);
    const PetscReal            kt  = ClothSpringTangentStiffness(&x[3 * a], &x[3 * b], cloth->springs.rest[s], fam, mat);

    if (a < nl) {
      kmax[CLOTH_NUM_FAMILIES * a + fam]  = PetscMax(kmax[CLOTH_NUM_FAMILIES * a + fam], kt);
      kdmax[CLOTH_NUM_FAMILIES * a + fam] = PetscMax(kdmax[CLOTH_NUM_FAMILIES * a + fam], mat->kd);
    }
    if (b < nl) {
      kmax[CLOTH_NUM_FAMILIES * b + fam]  = PetscMax(kmax[CLOTH_NUM_FAMILIES * b + fam], kt);
      kdmax[CLOTH_NUM_FAMILIES * b + fam] = PetscMax(kdmax[CLOTH_NUM_FAMILIES * b + fam], mat->kd);
    }
  }
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(cloth->X, &Xl));
  PetscFunctionReturn(0);
}

static PetscErrorCode HybridSplit(Cloth cloth)
{
  const PetscInt  nl = cloth->nlocal, nt = nl + cloth->nghost;
  const PetscReal h  = cloth->dt;
  PetscReal      *kmax, *kdmax, *bits, *ghostbits;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(CLOTH_NUM_FAMILIES * nl, &kmax, CLOTH_NUM_FAMILIES * nl, &kdmax));
  PetscCall(PetscMalloc2(nl, &bits, nt, &ghostbits));
  PetscCall(ClothFamilyStiffness(cloth, kmax, kdmax));
  for (PetscInt l = 0; l < nl; l++) {
    PetscInt pass = 0;

    cloth->kappa[l] = 0;
    for (PetscInt fam = 0; fam < CLOTH_NUM_FAMILIES; fam++) {
      const PetscReal kappa = cloth->pinned[l] ? 0 : (h / cloth->mass[l]) * (kmax[CLOTH_NUM_FAMILIES * l + fam] * h + 2 * kdmax[CLOTH_NUM_FAMILIES * l + fam]);

      cloth->kappa[l] = PetscMax(cloth->kappa[l], kappa);
      if (kappa <= cloth->threshold) pass |= 1 << fam;
    }
    bits[l] = pass;
  }
  /* a spring's verdict needs the other end's too */
  PetscCall(ClothExchangeLabels(cloth, bits, ghostbits));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];
    const PetscInt both = (PetscInt)ghostbits[a] & (PetscInt)ghostbits[b];

    cloth->springs.implicit[s] = (PetscBool)(!(both & (1 << cloth->springs.family[s])) && !(cloth->pinned[a] && cloth->pinned[b]));
  }
  PetscCall(PetscFree2(kmax, kdmax));
  PetscCall(PetscFree2(bits, ghostbits));
  PetscFunctionReturn(0);
}

/* Decide which springs are implicit this step, number the implicit particles (the rows of the
   system, contiguous per rank) and note whether the matrix pattern changed */
PetscErrorCode ClothEvaluateCriterion(Cloth cloth)
{
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt       nimpl = 0, nrows = 0, start;
  PetscReal     *rows, *lrows;
  PetscBool      changed = PETSC_FALSE;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Criterion, cloth, 0, 0, 0));
  switch (cloth->integrator) {
  case CLOTH_HYBRID:
    PetscCall(HybridSplit(cloth));
    break;
  case CLOTH_IMPLICIT:
    PetscCall(AllSprings(cloth, PETSC_TRUE));
    break;
  default:
    PetscCall(AllSprings(cloth, PETSC_FALSE));
  }
  for (PetscInt l = 0; l < nt; l++) cloth->implicit_particle[l] = PETSC_FALSE;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!cloth->springs.implicit[s]) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e];

      if (!cloth->pinned[p]) cloth->implicit_particle[p] = PETSC_TRUE;
    }
  }
  for (PetscInt l = 0; l < nl; l++) {
    nimpl += cloth->implicit_particle[l];
    nrows += cloth->all_rows ? !cloth->pinned[l] : cloth->implicit_particle[l];
  }
  cloth->nimplicit_local = nimpl;
  cloth->nrows_local     = nrows;
  PetscCall(PetscMalloc2(nl, &rows, nt, &lrows));
  PetscCallMPI(MPI_Scan(&nrows, &start, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  start -= nrows;
  for (PetscInt l = 0, k = start; l < nl; l++) rows[l] = (cloth->all_rows ? !cloth->pinned[l] : cloth->implicit_particle[l]) ? k++ : -1;
  PetscCall(ClothExchangeLabels(cloth, rows, lrows));
  for (PetscInt l = 0; l < nt; l++) cloth->row[l] = (PetscInt)lrows[l];
  PetscCall(PetscFree2(rows, lrows));

  for (PetscInt s = 0; s < cloth->springs.n && !changed; s++) changed = (PetscBool)(cloth->springs.implicit[s] != cloth->implicit_prev[s]);
  PetscCallMPI(MPIU_Allreduce(&changed, &cloth->pattern_changed, 1, MPIU_BOOL, MPI_LOR, PetscObjectComm((PetscObject)cloth)));
  if (!cloth->A) cloth->pattern_changed = PETSC_TRUE;
  PetscCall(PetscArraycpy(cloth->implicit_prev, cloth->springs.implicit, cloth->springs.n));
  PetscCall(PetscLogEventEnd(CLOTH_Criterion, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

static PetscInt Find(PetscInt *parent, PetscInt i)
{
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i         = parent[i];
  }
  return i;
}

/* Connected components of the implicit spring graph over the implicit particles, in parallel:
   union-find on each rank's springs, then the smallest row number of each component spreads
   across ranks through the ghosts until nothing changes. Pinned particles are no node: two
   regions that meet only at a pin are independent. Counts the components, the largest one's
   particles, and those that cross ranks (a member has an implicit spring to another rank's). */
PetscErrorCode ClothCountSubregions(Cloth cloth, PetscInt *count, PetscInt *largest, PetscInt *crossing)
{
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt      *parent, roots = 0;
  PetscReal     *label, *local, *best, max;
  PetscBool      changed = PETSC_TRUE, *boundary;
  Vec            size, cross;
  PetscInt       rlo, rhi, ncross = 0;
  const PetscScalar *sz, *cr;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Subregions, cloth, 0, 0, 0));
  PetscCall(PetscMalloc5(nt, &parent, nl, &label, nt, &local, nt, &best, nl, &boundary));
  for (PetscInt l = 0; l < nl; l++) {
    label[l]    = cloth->row[l];
    boundary[l] = PETSC_FALSE;
  }
  PetscCall(ClothExchangeLabels(cloth, label, local));
  for (PetscInt l = 0; l < nt; l++) parent[l] = l;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    if (cloth->springs.implicit[s] && cloth->implicit_particle[a] && cloth->implicit_particle[b]) {
      const PetscInt ra = Find(parent, a), rb = Find(parent, b);

      if (ra != rb) parent[PetscMax(ra, rb)] = PetscMin(ra, rb);
      if (a < nl && b >= nl) boundary[a] = PETSC_TRUE;
      if (b < nl && a >= nl) boundary[b] = PETSC_TRUE;
    }
  }
  while (changed) {
    PetscBool mine = PETSC_FALSE;

    for (PetscInt l = 0; l < nt; l++) best[l] = PETSC_MAX_REAL;
    for (PetscInt l = 0; l < nt; l++)
      if (cloth->implicit_particle[l]) best[Find(parent, l)] = PetscMin(best[Find(parent, l)], local[l]);
    for (PetscInt l = 0; l < nl; l++) {
      if (!cloth->implicit_particle[l]) continue;
      if (best[Find(parent, l)] < label[l]) {
        label[l] = best[Find(parent, l)];
        mine     = PETSC_TRUE;
      }
    }
    PetscCallMPI(MPIU_Allreduce(&mine, &changed, 1, MPIU_BOOL, MPI_LOR, PetscObjectComm((PetscObject)cloth)));
    if (changed) PetscCall(ClothExchangeLabels(cloth, label, local));
  }
  for (PetscInt l = 0; l < nl; l++)
    if (cloth->implicit_particle[l] && label[l] == cloth->row[l]) roots++;
  PetscCallMPI(MPIU_Allreduce(&roots, count, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));

  /* sizes and crossings, gathered at each component's root row */
  PetscCall(VecCreateMPI(PetscObjectComm((PetscObject)cloth), cloth->nrows_local, PETSC_DETERMINE, &size));
  PetscCall(VecDuplicate(size, &cross));
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt root = (PetscInt)label[l];

    if (!cloth->implicit_particle[l]) continue;
    PetscCall(VecSetValue(size, root, 1.0, ADD_VALUES));
    if (boundary[l]) PetscCall(VecSetValue(cross, root, 1.0, ADD_VALUES));
  }
  PetscCall(VecAssemblyBegin(size));
  PetscCall(VecAssemblyBegin(cross));
  PetscCall(VecAssemblyEnd(size));
  PetscCall(VecAssemblyEnd(cross));
  PetscCall(VecMax(size, NULL, &max));
  *largest = (PetscInt)max;
  PetscCall(VecGetOwnershipRange(cross, &rlo, &rhi));
  PetscCall(VecGetArrayRead(cross, &cr));
  PetscCall(VecGetArrayRead(size, &sz));
  for (PetscInt i = 0; i < rhi - rlo; i++) ncross += sz[i] > 0 && cr[i] > 0;
  /* a component whose root is on another rank crosses; one rooted here crosses if its count says so */
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt root = (PetscInt)label[l];

    cloth->crossing[l] = (PetscBool)(cloth->implicit_particle[l] && (root < rlo || root >= rhi || cr[root - rlo] > 0));
  }
  PetscCall(VecRestoreArrayRead(size, &sz));
  PetscCall(VecRestoreArrayRead(cross, &cr));
  PetscCallMPI(MPIU_Allreduce(&ncross, crossing, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  PetscCall(VecDestroy(&size));
  PetscCall(VecDestroy(&cross));
  PetscCall(PetscFree5(parent, label, local, best, boundary));
  PetscCall(PetscLogEventEnd(CLOTH_Subregions, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}
