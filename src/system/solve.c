/* The solve of the implicit system for the implicit rows' dv: from the explicit guess or zero, by
   the global KSP or the subregions' (local_solve.c), a failed solve taken on by CG, and the true
   residual whatever norm the KSP used. Each solve says what it did in a ClothSolveReport. */
#include "system.h"
#include "split/split.h"
#include "contact/contact.h"

/* |b - A dv| of the current dv */
static PetscErrorCode ResidualNorm(Cloth cloth, PetscReal *rnorm)
{
  PetscFunctionBegin;
  PetscCall(MatMult(cloth->system->A, cloth->system->dv, cloth->system->r));
  PetscCall(VecAYPX(cloth->system->r, -1.0, cloth->system->b));
  PetscCall(VecNorm(cloth->system->r, NORM_2, rnorm));
  PetscFunctionReturn(0);
}

/* A failed solve can leave an iterate worse than none (a preconditioner that failed: non-finite
   entries, or finite ones whose residual overflows): the fallback then starts from zero. The
   entries are tested one by one, since PETSc's max norm passes over NaN. */
static PetscErrorCode RestartIfWorseThanZero(Cloth cloth)
{
  const PetscScalar *x;
  PetscInt           n;
  PetscBool          finite = PETSC_TRUE, all;
  PetscReal          rnorm, bnorm;

  PetscFunctionBegin;
  PetscCall(VecGetLocalSize(cloth->system->dv, &n));
  PetscCall(VecGetArrayRead(cloth->system->dv, &x));
  for (PetscInt i = 0; i < n && finite; i++) finite = (PetscBool)!PetscIsInfOrNanScalar(x[i]);
  PetscCall(VecRestoreArrayRead(cloth->system->dv, &x));
  PetscCallMPI(MPIU_Allreduce(&finite, &all, 1, MPIU_BOOL, MPI_LAND, PetscObjectComm((PetscObject)cloth)));
  if (all) {
    PetscCall(ResidualNorm(cloth, &rnorm));
    PetscCall(VecNorm(cloth->system->b, NORM_2, &bnorm));
    all = (PetscBool)(rnorm <= bnorm); /* false for NaN too */
  }
  if (!all) PetscCall(VecSet(cloth->system->dv, 0));
  PetscFunctionReturn(0);
}

/* -hc_ksp_fallback cg: a solve that failed (the hybrid's Richardson + SOR cannot converge once
   h^2 k / m is in the thousands, docs/stability.md, finding 1) is taken on from its last iterate by
   CG with symmetric SOR on the whole system, to the main KSP's rtol in the true residual. Its
   options prefix is hc_fallback_ (-hc_fallback_ksp_max_it, ...). The first fallback of a run says
   so on stdout, once. */
static PetscErrorCode SolveFallback(Cloth cloth, ClothSolveReport *report)
{
  PetscReal rtol, abstol;
  PetscInt  its;
  PC        pc;

  PetscFunctionBegin;
  if (!cloth->system->fallback_ksp) {
    PetscCall(KSPCreate(PetscObjectComm((PetscObject)cloth), &cloth->system->fallback_ksp));
    PetscCall(KSPSetOptionsPrefix(cloth->system->fallback_ksp, ((PetscObject)cloth)->prefix));
    PetscCall(KSPAppendOptionsPrefix(cloth->system->fallback_ksp, "hc_fallback_"));
    PetscCall(KSPSetType(cloth->system->fallback_ksp, KSPCG));
    PetscCall(KSPGetPC(cloth->system->fallback_ksp, &pc));
    PetscCall(PCSetType(pc, PCSOR));
    PetscCall(PCSORSetSymmetric(pc, SOR_LOCAL_SYMMETRIC_SWEEP));
    PetscCall(KSPGetTolerances(cloth->system->ksp, &rtol, &abstol, NULL, NULL));
    PetscCall(KSPSetTolerances(cloth->system->fallback_ksp, rtol, abstol, PETSC_DEFAULT, 10000));
    PetscCall(KSPSetNormType(cloth->system->fallback_ksp, KSP_NORM_UNPRECONDITIONED));
    PetscCall(KSPSetInitialGuessNonzero(cloth->system->fallback_ksp, PETSC_TRUE));
    PetscCall(KSPSetFromOptions(cloth->system->fallback_ksp));
    {
      PetscBool preonly; /* the fallback goes on from the failed solve's last iterate */

      PetscCall(PetscObjectTypeCompareAny((PetscObject)cloth->system->fallback_ksp, &preonly, KSPPREONLY, KSPNONE, ""));
      PetscCheck(!preonly, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
                 "-hc_fallback_ksp_type %s cannot go on from the failed solve's last iterate: choose an iterative KSP (the default is cg), or -hc_ksp_fallback none",
                 ((PetscObject)cloth->system->fallback_ksp)->type_name);
    }
  }
  if (!cloth->system->fallback_noted) {
    cloth->system->fallback_noted = PETSC_TRUE;
    PetscCall(
      PetscPrintf(PetscObjectComm((PetscObject)cloth),
                  "NOTE: step %" PetscInt_FMT " (t = %g): the linear solve did not converge (%s after %" PetscInt_FMT
                  " iterations); CG with symmetric SOR takes it on (-hc_ksp_fallback cg), here and in every step it happens again (stats ksp_fallbacks). For such a scene -ksp_type cg saves the failed iterations\n",
                  cloth->step + 1, (double)cloth->time, KSPConvergedReasons[report->reason], report->iterations));
  }
  PetscCall(RestartIfWorseThanZero(cloth));
  PetscCall(KSPSetOperators(cloth->system->fallback_ksp, cloth->system->A, cloth->system->A));
  PetscCall(KSPSolve(cloth->system->fallback_ksp, cloth->system->b, cloth->system->dv));
  PetscCall(KSPGetIterationNumber(cloth->system->fallback_ksp, &its));
  PetscCall(KSPGetConvergedReason(cloth->system->fallback_ksp, &report->reason));
  report->iterations += its;
  report->fallbacks++;
  PetscFunctionReturn(0);
}

/* Solve for the implicit particles' dv, the system linearised at (X, V) with forces F there (see
   Assemble for W and newton). DV holds, on owned particles, the initial guess on entry (the explicit
   update h f/m, the paper's, or a Newton iterate) and the solution on the implicit rows on exit. */
PetscErrorCode ClothSystemSolveAt(Cloth cloth, Vec X, Vec V, Vec F, Vec W, PetscBool newton, Vec DV, ClothSolveReport *report)
{
  const PetscScalar *f, *sol;
  PetscScalar       *dvel, *guess;
  PetscInt           rstart;
  PetscReal          bnorm, rnorm;

  PetscFunctionBegin;
  PetscCall(VecGetArrayRead(F, &f));
  PetscCall(ClothSystemAssemble(cloth, X, V, f, W, newton));
  PetscCall(VecRestoreArrayRead(F, &f));
  PetscCall(VecGetOwnershipRange(cloth->system->dv, &rstart, NULL));
  rstart /= 3;
  PetscCall(VecGetArray(DV, &dvel));
  PetscCall(VecGetArray(cloth->system->dv, &guess));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->split->row[l] >= 0)
      for (PetscInt c = 0; c < 3; c++) guess[3 * (cloth->split->row[l] - rstart) + c] = dvel[3 * l + c];
  PetscCall(VecRestoreArray(cloth->system->dv, &guess));

  PetscCall(PetscLogEventBegin(CLOTH_Solve, cloth, 0, 0, 0));
  PetscCall(VecNorm(cloth->system->b, NORM_2, &bnorm));
  if (cloth->system->explicit_guess) {
    /* where h^2 k/m is large the explicit update can be a far worse guess than none (its residual
       thousands of times |b|, which also trips the divergence test): then start from zero */
    PetscCall(ResidualNorm(cloth, &rnorm));
    if (rnorm > bnorm) PetscCall(VecSet(cloth->system->dv, 0));
  }
  report->fallbacks  = 0;
  report->iterations = 0;
  PetscCall(ClothSolverChoose(cloth, report)); /* -hc_solver (policy.c) */
  if (cloth->system->local_solve) PetscCall(ClothSystemSolveLocal(cloth, report));
  else if (report->solver == CLOTH_CHOICE_KSP) {
    PetscBool stiff;

    PetscCall(KSPSolve(cloth->system->ksp, cloth->system->b, cloth->system->dv));
    PetscCall(KSPGetIterationNumber(cloth->system->ksp, &report->iterations));
    PetscCall(KSPGetConvergedReason(cloth->system->ksp, &report->reason));
    PetscCall(ClothSolverAfterKSP(cloth, report, &stiff));
    if (stiff) PetscCall(ClothSolverSolveStiff(cloth, X, report));
  } else PetscCall(ClothSolverSolveStiff(cloth, X, report));
  if (report->reason < 0 && cloth->system->fallback) PetscCall(SolveFallback(cloth, report));
  /* the true residual, whatever norm the KSP used (none, for fixed SOR sweeps) */
  PetscCall(ResidualNorm(cloth, &rnorm));
  if (report->solver != CLOTH_CHOICE_KSP) {
    PetscBool view; /* PETSc's own viewer shows the step's own KSP only */

    PetscCall(PetscOptionsHasName(NULL, ((PetscObject)cloth)->prefix, "-ksp_view_final_residual", &view));
    if (view) PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "KSP final norm of residual %g (the stiff KSP, -hc_stiff_)\n", (double)rnorm));
  }
  PetscCall(PetscLogEventEnd(CLOTH_Solve, cloth, 0, 0, 0));
  report->residual = bnorm > 0 ? rnorm / bnorm : rnorm;
  if (report->reason < 0 && !cloth->system->fail_retry) {
    PetscCheck(!cloth->system->fail_error, PetscObjectComm((PetscObject)cloth), PETSC_ERR_NOT_CONVERGED,
               "Step %" PetscInt_FMT " (t = %g): the linear solve failed, %s after %" PetscInt_FMT
               " iterations, relative residual %g%s. Raise -ksp_max_it, change -ksp_type/-pc_type, lower -hc_dt, or pass -hc_ksp_fail warn to go on",
               cloth->step + 1, (double)cloth->time, KSPConvergedReasons[report->reason], report->iterations, (double)report->residual,
               cloth->system->fallback ? " (with the CG fallback)" : "");
    PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth),
                          "WARNING: step %" PetscInt_FMT " (t = %g): linear solve %s after %" PetscInt_FMT
                          " iterations, relative residual %g; going on (-hc_ksp_fail warn)\n",
                          cloth->step + 1, (double)cloth->time, KSPConvergedReasons[report->reason], report->iterations, (double)report->residual));
  }
  PetscCall(VecGetArrayRead(cloth->system->dv, &sol));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->split->row[l] >= 0)
      for (PetscInt c = 0; c < 3; c++) dvel[3 * l + c] = sol[3 * (cloth->split->row[l] - rstart) + c];
  PetscCall(VecRestoreArrayRead(cloth->system->dv, &sol));
  PetscCall(VecRestoreArray(DV, &dvel));
  PetscCall(ClothContactEnforce(cloth, DV));
  /* the step's further solves (Newton iterations, contacts) have the same implicit springs: they
     refill this matrix, and the subregions' */
  cloth->split->pattern_changed = PETSC_FALSE;
  PetscFunctionReturn(0);
}

/* The paper's step: linearised at the step's start */
PetscErrorCode ClothSystemSolve(Cloth cloth, Vec DV, ClothSolveReport *report)
{
  PetscFunctionBegin;
  PetscCall(ClothSystemSolveAt(cloth, cloth->X, cloth->V, cloth->F, cloth->V, PETSC_FALSE, DV, report));
  PetscFunctionReturn(0);
}
