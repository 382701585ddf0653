/* The one semi-implicit Euler step shared by `explicit`, `implicit` and `hybrid`: they differ only
   in which springs their split op sends into the matrix. With no implicit spring it is exactly
   symplectic Euler, v' = v + h f/m, x' = x + h v'. */
#include "integrators.h"
#include "split/split.h"
#include "system/system.h"
#include "contact/contact.h"
#include "parallel/parallel.h"

/* At most this many solves per step with -hc_contact solve: each constrains the particles the last
   one took into a collider (contact/constraints.c); what the last one still takes in, the
   projection after the step pushes out */
#define CONTACT_ROUNDS 4

PetscErrorCode ClothEulerSetUpData(Cloth cloth, ClothEuler *euler)
{
  PetscFunctionBegin;
  PetscCall(VecDuplicate(cloth->F, &euler->dv));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEulerDestroyData(ClothEuler *euler)
{
  PetscFunctionBegin;
  PetscCall(VecDestroy(&euler->dv));
  PetscCall(VecDestroy(&euler->Xl));
  PetscCall(VecDestroy(&euler->Vl));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSetUp_Euler(Cloth cloth)
{
  ClothEuler *euler;

  PetscFunctionBegin;
  PetscCall(PetscNew(&euler));
  PetscCall(ClothEulerSetUpData(cloth, euler));
  cloth->data = euler;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothDestroy_Euler(Cloth cloth)
{
  PetscFunctionBegin;
  if (cloth->data) PetscCall(ClothEulerDestroyData((ClothEuler *)cloth->data));
  PetscCall(PetscFree(cloth->data));
  PetscFunctionReturn(0);
}

/* The local error of the step from velocity V0: backward Euler's is h^2/2 times the second
   derivative, in position h (v' - v)/2 (the step's x' = x + h v' against the trapezoidal
   x + h (v + v')/2), in velocity h^2 v[t', t, t_prev] from the velocities' divided difference
   (PETSc's TSTHETA estimates so, by backward differences), 0 without a previous velocity. Order 1. */
PetscErrorCode ClothEstimate_Euler(Cloth cloth, Vec V0, const ClothPast *past, Vec Ex, Vec Ev, PetscInt *order)
{
  const PetscReal h = cloth->dt;

  PetscFunctionBegin;
  PetscCall(VecWAXPY(Ex, -1.0, V0, cloth->V));
  PetscCall(VecScale(Ex, 0.5 * h));
  if (past->n) {
    const PetscReal h1 = past->h[0];

    /* h^2 ((v' - v) / h - (v - v_prev) / h1) / (h + h1) */
    PetscCall(VecAXPBYPCZ(Ev, h / (h + h1), -(h / (h + h1)) * (1 + h / h1), 0, cloth->V, V0));
    PetscCall(VecAXPY(Ev, h * h / (h1 * (h + h1)), past->v[0]));
  } else PetscCall(VecSet(Ev, 0));
  *order = 1;
  PetscFunctionReturn(0);
}

/* The implicit rows' dv into DV: the paper's solve (or the one linearised at (Xl, Vl) = (x + h (v +
   W), v + W) when W is given), the Newton iterations asked for, and again for each round of new
   contacts. The report sums the iterations of every solve; the reason and the residual are the
   last solve's. */
static PetscErrorCode SolveWithContact(Cloth cloth, Vec Xl, Vec Vl, Vec W, Vec DV, ClothStepReport *report)
{
  PetscBool added = PETSC_TRUE;

  PetscFunctionBegin;
  for (PetscInt round = 0; round < CONTACT_ROUNDS; round++) {
    ClothSolveReport  solve;
    ClothNewtonReport newton;

    if (round) PetscCall(ClothContactDetect(cloth, DV, &added));
    if (!added) break;
    if (W) PetscCall(ClothSystemSolveAt(cloth, Xl, Vl, cloth->F, W, PETSC_TRUE, DV, &solve));
    else PetscCall(ClothSystemSolve(cloth, DV, &solve));
    report->ksp_reason       = solve.reason;
    report->ksp_residual     = solve.residual;
    report->solver           = solve.solver;
    report->solver_estimate  = solve.estimate;
    /* the global stiff KSP solves every subregion; the local solve chooses per subregion */
    report->stiff_subregions = cloth->system->local_solve ? solve.stiff_subregions : solve.solver != CLOTH_CHOICE_KSP ? report->subregions : 0;
    PetscCall(ClothNewtonIterate(cloth, Xl, Vl, DV, &newton));
    if (newton.iterations > 1) {
      report->ksp_reason   = newton.reason;
      report->ksp_residual = newton.ksp_residual;
    }
    report->ksp_iterations += solve.iterations + newton.ksp_iterations;
    report->ksp_fallbacks += solve.fallbacks + newton.fallbacks;
    report->newton_iterations += newton.iterations;
    report->newton_residual = newton.residual;
  }
  report->contacts = cloth->contact->n;
  PetscFunctionReturn(0);
}

/*
  ClothStep_EulerAt - the step of backward Euler from (x, v) = (cloth->X, cloth->V) linearised at
  (x + h (v + W), v + W) rather than at the start: every force, the explicit springs' too, is
  evaluated there, and the implicit rows solve the Newton system of that point (assembly.c). W NULL
  is the paper's step, linearised at the start (ClothStep_Euler). bdf2.c takes its steps so.
*/
PetscErrorCode ClothStep_EulerAt(Cloth cloth, Vec W, ClothStepReport *report)
{
  const PetscReal    h     = cloth->dt;
  ClothSplit         split = cloth->split;
  ClothEuler        *euler = (ClothEuler *)cloth->data;
  Vec                DV = euler->dv, Xl = cloth->X, Vl = cloth->V;
  PetscScalar       *dv, *x, *v;
  const PetscScalar *f;
  PetscInt           counts[2], total[2];

  PetscFunctionBegin;
  if (W) {
    if (!euler->Xl) {
      PetscCall(VecDuplicate(cloth->X, &euler->Xl));
      PetscCall(VecDuplicate(cloth->V, &euler->Vl));
    }
    Xl = euler->Xl;
    Vl = euler->Vl;
    PetscCall(VecWAXPY(Vl, 1.0, W, cloth->V));
    PetscCall(VecWAXPY(Xl, h, Vl, cloth->X));
    PetscCall(ClothGhostUpdate(cloth, W));
  }
  PetscCall(ClothComputeForces(cloth, Xl, Vl, cloth->F));
  if (cloth->ops->split) {
    PetscCall(PetscLogEventBegin(CLOTH_Criterion, cloth, 0, 0, 0));
    PetscCall(cloth->ops->split(cloth));
    PetscCall(ClothSplitNumberRows(cloth));
    PetscCall(PetscLogEventEnd(CLOTH_Criterion, cloth, 0, 0, 0));
  } else split->nimplicit_local = split->nrows_local = 0;

  /* the explicit update for every particle: final for explicit ones, the initial guess for the rest */
  PetscCall(VecGetArrayRead(cloth->F, &f));
  PetscCall(VecGetArray(DV, &dv));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    for (PetscInt c = 0; c < 3; c++) dv[3 * l + c] = cloth->pinned[l] ? 0 : h * f[3 * l + c] / cloth->mass[l];
  PetscCall(VecRestoreArray(DV, &dv));
  PetscCall(VecRestoreArrayRead(cloth->F, &f));

  counts[0] = split->nimplicit_local;
  counts[1] = split->nrows_local;
  PetscCallMPI(MPIU_Allreduce(counts, total, 2, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  report->implicit_particles = total[0];
  /* the subregions first: a local solve needs to know which of them cross ranks */
  if (total[0]) {
    ClothSubregionReport sub;

    PetscCall(ClothCountSubregions(cloth, &sub));
    report->subregions          = sub.count;
    report->largest_subregion   = sub.largest;
    report->crossing_subregions = sub.crossing;
    report->subregions_rank_min = sub.per_rank[0];
    report->subregions_rank_max = sub.per_rank[1];
  }
  /* every step starts free of contacts, also one with nothing to solve */
  PetscCall(ClothContactReset(cloth));
  if (total[1]) PetscCall(SolveWithContact(cloth, Xl, Vl, W, DV, report));

  PetscCall(VecGetArrayRead(DV, (const PetscScalar **)&dv));
  PetscCall(VecGetArray(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  /* a pinned particle keeps its prescribed velocity (zero, -hc_pin_velocity, or the twist's chord: pin_motion.c) */
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    for (PetscInt c = 0; c < 3; c++) {
      if (!cloth->pinned[l]) v[3 * l + c] += dv[3 * l + c];
      x[3 * l + c] += h * v[3 * l + c];
    }
  }
  PetscCall(ClothContactFriction(cloth, v));
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscCall(VecRestoreArrayRead(DV, (const PetscScalar **)&dv));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothStep_Euler(Cloth cloth, ClothStepReport *report)
{
  PetscFunctionBegin;
  PetscCall(ClothStep_EulerAt(cloth, NULL, report));
  PetscFunctionReturn(0);
}
