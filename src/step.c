/* The one semi-implicit Euler step shared by `explicit`, `implicit` and `hybrid`: they differ only
   in which springs the criterion sends into the matrix. With no implicit spring it is exactly
   symplectic Euler, v' = v + h f/m, x' = x + h v'. */
#include "clothimpl.h"

/* At most this many solves per step with -hc_contact solve: each constrains the particles the last
   one took into a collider (contact.c); what the last one still takes in, the projection after the
   step pushes out */
#define CONTACT_ROUNDS 4

/* The implicit rows' dv into DV: the paper's solve, the Newton iterations asked for, and again for
   each round of new contacts. The stats count the iterations of every solve. */
static PetscErrorCode SolveWithContact(Cloth cloth, Vec DV)
{
  PetscInt  its = 0, newton = 0;
  PetscBool added = PETSC_TRUE;

  PetscFunctionBegin;
  for (PetscInt round = 0; round < CONTACT_ROUNDS; round++) {
    if (round) PetscCall(ClothContactDetect(cloth, DV, &added));
    if (!added) break;
    PetscCall(ClothSystemSolve(cloth, DV));
    PetscCall(ClothNewtonIterate(cloth, DV));
    its += cloth->stats.ksp_iterations;
    newton += cloth->stats.newton_iterations;
  }
  cloth->stats.ksp_iterations    = its;
  cloth->stats.newton_iterations = newton;
  cloth->stats.contacts          = cloth->ncontacts;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothStepEuler(Cloth cloth)
{
  const PetscReal    h = cloth->dt;
  PetscScalar       *dv, *x, *v;
  const PetscScalar *f;
  PetscInt           counts[2], total[2];

  PetscFunctionBegin;
  PetscCall(ClothComputeForces(cloth, cloth->X, cloth->V, cloth->F));
  if (cloth->integrator != CLOTH_EXPLICIT) PetscCall(ClothEvaluateCriterion(cloth));
  else cloth->nimplicit_local = cloth->nrows_local = 0;

  /* the explicit update for every particle: final for explicit ones, the initial guess for the rest */
  PetscCall(VecGetArrayRead(cloth->F, &f));
  PetscCall(VecGetArray(cloth->Kv, &dv));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    for (PetscInt c = 0; c < 3; c++) dv[3 * l + c] = cloth->pinned[l] ? 0 : h * f[3 * l + c] / cloth->mass[l];
  PetscCall(VecRestoreArray(cloth->Kv, &dv));
  PetscCall(VecRestoreArrayRead(cloth->F, &f));

  counts[0] = cloth->nimplicit_local;
  counts[1] = cloth->nrows_local;
  PetscCallMPI(MPIU_Allreduce(counts, total, 2, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  cloth->stats.implicit_particles = total[0];
  /* the subregions first: a local solve needs to know which of them cross ranks */
  if (total[0]) PetscCall(ClothCountSubregions(cloth, &cloth->stats.subregions, &cloth->stats.largest_subregion, &cloth->stats.crossing_subregions));
  /* every step starts free of contacts, also one with nothing to solve */
  PetscCall(ClothContactReset(cloth));
  if (total[1]) PetscCall(SolveWithContact(cloth, cloth->Kv));

  PetscCall(VecGetArrayRead(cloth->Kv, (const PetscScalar **)&dv));
  PetscCall(VecGetArray(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  /* a pinned particle keeps its prescribed velocity (zero, or -hc_pin_velocity) */
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    for (PetscInt c = 0; c < 3; c++) {
      if (!cloth->pinned[l]) v[3 * l + c] += dv[3 * l + c];
      x[3 * l + c] += h * v[3 * l + c];
    }
  }
  PetscCall(ClothContactFriction(cloth, v));
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscCall(VecRestoreArrayRead(cloth->Kv, (const PetscScalar **)&dv));
  PetscFunctionReturn(0);
}
