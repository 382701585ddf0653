/* The split object: this step's verdicts, the implicit particles and their rows, and what the
   criterion needs of the springs (split.h). Which springs are implicit is the integrator's type's
   to say (its split op, integrators/); the paper's criterion is integrators/hybrid.c. */
#include "split.h"
#include "model/model.h"
#include "parallel/parallel.h"

PetscErrorCode ClothSplitCreate(ClothSplit *split)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(split));
  (*split)->threshold = 0.2;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSplitSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);

  PetscFunctionBegin;
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_hybrid_threshold",
                             "Bound on kappa = (h/m)(k_s h + 2 k_d) below which a particle's springs are explicit", CLOTH_NONNEGATIVE, &cloth->split->threshold,
                             NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_system_all_rows",
                             "Put every free particle into the linear system, explicit ones as diagonal rows (to measure what leaving them out saves)",
                             &cloth->split->all_rows, NULL));
  PetscFunctionReturn(0);
}

/* Every spring explicit, no particle implicit, kappa 0: the state before the first split */
PetscErrorCode ClothSplitSetUp(Cloth cloth)
{
  ClothSplit     split = cloth->split;
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost, ns = cloth->springs.n;

  PetscFunctionBegin;
  PetscCall(PetscCalloc4(ns, &split->implicit, ns, &split->implicit_prev, nl, &split->kappa, nt, &split->implicit_particle));
  PetscCall(PetscCalloc2(nt, &split->row, nl, &split->crossing));
  for (PetscInt l = 0; l < nt; l++) split->row[l] = -1;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSplitDestroy(ClothSplit *split)
{
  PetscFunctionBegin;
  if (!*split) PetscFunctionReturn(0);
  PetscCall(PetscFree4((*split)->implicit, (*split)->implicit_prev, (*split)->kappa, (*split)->implicit_particle));
  PetscCall(PetscFree2((*split)->row, (*split)->crossing));
  PetscCall(PetscFree(*split));
  PetscFunctionReturn(0);
}

/* Every spring implicit (but those between two pins), or every one explicit */
PetscErrorCode ClothSplitAll(Cloth cloth, PetscBool implicit)
{
  PetscFunctionBegin;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    cloth->split->implicit[s] = (PetscBool)(implicit && !(cloth->pinned[a] && cloth->pinned[b]));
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

/* After the type's split op set this step's verdicts: the implicit particles, their rows of the
   system (contiguous per rank), and whether the matrix pattern changed */
PetscErrorCode ClothSplitNumberRows(Cloth cloth)
{
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt       nimpl = 0, nrows = 0, start;
  PetscReal     *rows, *lrows;
  PetscBool      changed = PETSC_FALSE;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < nt; l++) cloth->split->implicit_particle[l] = PETSC_FALSE;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!cloth->split->implicit[s]) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e];

      if (!cloth->pinned[p]) cloth->split->implicit_particle[p] = PETSC_TRUE;
    }
  }
  for (PetscInt l = 0; l < nl; l++) {
    nimpl += cloth->split->implicit_particle[l];
    nrows += cloth->split->all_rows ? !cloth->pinned[l] : cloth->split->implicit_particle[l];
  }
  cloth->split->nimplicit_local = nimpl;
  cloth->split->nrows_local     = nrows;
  PetscCall(PetscMalloc2(nl, &rows, nt, &lrows));
  PetscCallMPI(MPI_Scan(&nrows, &start, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  start -= nrows;
  for (PetscInt l = 0, k = start; l < nl; l++) rows[l] = (cloth->split->all_rows ? !cloth->pinned[l] : cloth->split->implicit_particle[l]) ? k++ : -1;
  PetscCall(ClothExchangeLabels(cloth, rows, lrows));
  for (PetscInt l = 0; l < nt; l++) cloth->split->row[l] = (PetscInt)lrows[l];
  PetscCall(PetscFree2(rows, lrows));

  for (PetscInt s = 0; s < cloth->springs.n && !changed; s++) changed = (PetscBool)(cloth->split->implicit[s] != cloth->split->implicit_prev[s]);
  PetscCallMPI(MPIU_Allreduce(&changed, &cloth->split->pattern_changed, 1, MPIU_BOOL, MPI_LOR, PetscObjectComm((PetscObject)cloth)));
  PetscCall(PetscArraycpy(cloth->split->implicit_prev, cloth->split->implicit, cloth->springs.n));
  PetscFunctionReturn(0);
}
