/* The system object's life cycle and options, and its KSPs: the integrator's type gives the
   default solver (its configureksp op: Richardson + SOR for the hybrid, CG + Jacobi for implicit),
   then the user's PETSc flags win */
#include "system.h"

PetscErrorCode ClothSystemCreate(ClothSystem *system)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(system));
  (*system)->fail_error     = PETSC_TRUE;
  (*system)->explicit_guess = PETSC_TRUE;
  (*system)->aij_fill       = PETSC_TRUE;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSystemSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  ClothSystem       system = cloth->system;
  const char *const fail[] = {"warn", "error"}, *const guess[] = {"zero", "explicit"}, *const fallback[] = {"none", "cg"}, *const solve[] = {"global", "local"};
  PetscInt mode;

  PetscFunctionBegin;
  mode = system->fail_error;
  PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_ksp_fail", "When the linear solve fails: stop with an error, or warn and go on", fail, 2, &mode, NULL));
  system->fail_error = (PetscBool)mode;
  mode               = system->fallback;
  PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_ksp_fallback",
                              "A linear solve that fails is taken on by CG with symmetric SOR (cg, the hybrid's default) or not (none, the implicit's)",
                              fallback, 2, &mode, NULL));
  system->fallback = (PetscBool)mode;
  mode             = system->explicit_guess;
  PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_initial_guess", "Initial guess of the linear solve: explicit (h M^-1 f, the paper's) or zero", guess, 2,
                              &mode, NULL));
  system->explicit_guess = (PetscBool)mode;
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_aij_fill",
                             "Refill an AIJ matrix's values in place while its pattern holds, instead of MatSetValuesBlocked", &system->aij_fill, NULL));
  mode = system->local_solve;
  PetscCall(
    ClothOptionsEList(PetscOptionsObject, "-hc_subregion_solve",
                      "global: one KSP over every implicit row; local: subregions inside one rank solved there without communication, the rest by one KSP, "
                      "the policy choosing per subregion",
                      solve, 2, &mode, NULL));
  system->local_solve = (PetscBool)mode;
  PetscCall(ClothSolverSetFromOptions(PetscOptionsObject, cloth));
  PetscFunctionReturn(0);
}

/* The global KSP, for an integrator that solves a system */
PetscErrorCode ClothSystemSetUp(Cloth cloth)
{
  PetscFunctionBegin;
  if (!ClothHasSystem(cloth)) PetscFunctionReturn(0);
  PetscCall(KSPCreate(PetscObjectComm((PetscObject)cloth), &cloth->system->ksp));
  PetscCall(ClothSystemConfigureKSP(cloth, cloth->system->ksp));
  PetscCall(ClothSolverWatchKSP(cloth, cloth->system->ksp, &cloth->system->watch));
  PetscFunctionReturn(0);
}

/* What was made for the rows a rank holds: the matrix, its vectors, the fallback's and the local
   solves' KSPs (a repartition, cloth/balance.c). The step's own KSP and the stiff one stay, the
   objects a user holds: the next matrix resets them (ClothSystemSetOperators); so do the options
   and what the policy remembers. */
PetscErrorCode ClothSystemReset(ClothSystem s)
{
  PetscFunctionBegin;
  PetscCall(PetscFree(s->aij_pos));
  PetscCall(PetscFree(s->blk_ptr));
  PetscCall(PetscFree3(s->blk_col, s->slot, s->blk_val));
  PetscCall(MatDestroy(&s->A));
  PetscCall(VecDestroy(&s->b));
  PetscCall(VecDestroy(&s->dv));
  PetscCall(VecDestroy(&s->r));
  PetscCall(KSPDestroy(&s->fallback_ksp));
  for (PetscInt g = 0; g < 2; g++) {
    PetscCall(KSPDestroy(&s->ksp_local[g])); /* they own their watches */
    PetscCall(KSPDestroy(&s->ksp_cross[g]));
    PetscCall(MatDestroy(&s->A_local[g]));
    PetscCall(VecDestroy(&s->b_local[g]));
    PetscCall(VecDestroy(&s->x_local[g]));
    s->watch_local[g] = NULL;
  }
  PetscCall(MatDestroy(&s->A_cross));
  PetscCall(PetscFree(s->local_group));
  s->aij_mapped = PETSC_FALSE;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSystemDestroy(ClothSystem *system)
{
  PetscFunctionBegin;
  if (!*system) PetscFunctionReturn(0);
  PetscCall(ClothSystemReset(*system));
  PetscCall(KSPDestroy(&(*system)->ksp)); /* it owns the stagnation watch */
  PetscCall(KSPDestroy(&(*system)->ksp_stiff));
  PetscCall(PetscFree(*system));
  PetscFunctionReturn(0);
}

/* KSPConvergedDefault under another name: Richardson+SOR takes a shortcut that runs -ksp_max_it
   sweeps and ignores -ksp_rtol whenever the convergence test is the default one (DESIGN.md) */
static PetscErrorCode ConvergedTolerance(KSP ksp, PetscInt it, PetscReal rnorm, KSPConvergedReason *reason, void *ctx)
{
  PetscFunctionBegin;
  PetscCall(KSPConvergedDefault(ksp, it, rnorm, reason, ctx));
  PetscFunctionReturn(0);
}

/* -mat_type sbaij stores the upper triangle only, and PETSc 3.18 has no SOR sweep on it with 3x3
   blocks ("SSOR for block size > 1 is not yet implemented", deep inside the first solve): say so at
   set-up, with what works, for the solver and for the CG fallback (which sweeps SOR too) */
static PetscErrorCode CheckMatType(Cloth cloth, PC pc)
{
  char      type[256] = "", fallback[256];
  PetscBool given, sbaij, sor, fallback_pc;

  PetscFunctionBegin;
  PetscCall(PetscOptionsGetString(NULL, ((PetscObject)cloth)->prefix, "-mat_type", type, sizeof(type), &given));
  if (!given) PetscFunctionReturn(0);
  PetscCall(PetscStrendswith(type, "sbaij", &sbaij));
  if (!sbaij) PetscFunctionReturn(0);
  PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCSOR, &sor));
  PetscCheck(!sor, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
             "-mat_type %s has no SOR sweep with 3x3 blocks in PETSc 3.18, and SOR is this run's preconditioner: give -pc_type jacobi, icc, cholesky or gamg "
             "with it, or keep -mat_type aij (the default) or baij for SOR",
             type);
  PetscCall(ClothOptionsPrefixed(cloth, "hc_fallback_", fallback, sizeof(fallback)));
  PetscCall(PetscOptionsHasName(NULL, fallback + 1, "-pc_type", &fallback_pc));
  PetscCheck(!cloth->system->fallback || fallback_pc, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
             "-mat_type %s has no SOR sweep with 3x3 blocks in PETSc 3.18, and the CG fallback of a failed solve sweeps SOR: give -hc_fallback_pc_type "
             "(jacobi, icc, ...) or -hc_ksp_fallback none with it",
             type);
  PetscFunctionReturn(0);
}

/* The integrator's default solver, then the user's flags */
PetscErrorCode ClothSystemConfigureKSP(Cloth cloth, KSP ksp)
{
  PC          pc;
  KSPNormType norm;
  void       *ctx;

  PetscFunctionBegin;
  PetscCall(KSPSetOptionsPrefix(ksp, ((PetscObject)cloth)->prefix)); /* the cloth's -ksp_ and -pc_ flags */
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(cloth->ops->configureksp(cloth, ksp));
  PetscCall(KSPSetInitialGuessNonzero(ksp, cloth->system->explicit_guess));
  PetscCall(KSPSetFromOptions(ksp));
  {
    /* preonly applies the preconditioner once and cannot start from a guess: say which option fixes it, at set-up, rather than PETSc at the first solve */
    PetscBool   preonly;
    const char *prefix;

    PetscCall(PetscObjectTypeCompareAny((PetscObject)ksp, &preonly, KSPPREONLY, KSPNONE, ""));
    PetscCall(KSPGetOptionsPrefix(ksp, &prefix));
    PetscCheck(!preonly || !cloth->system->explicit_guess, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
               "-%sksp_type %s applies the preconditioner once and cannot start from the explicit initial guess (-hc_initial_guess explicit, the default): add "
               "-hc_initial_guess zero",
               prefix ? prefix : "", ((PetscObject)ksp)->type_name);
  }
  {
    /* CG needs a symmetric preconditioner: the hybrid's forward SOR sweep is not, so with -ksp_type cg
       and no sweep chosen by the user, sweep symmetrically */
    PetscBool   cg, sor, chosen = PETSC_FALSE;
    const char *sweeps[] = {"-pc_sor_symmetric",       "-pc_sor_forward",       "-pc_sor_backward",
                            "-pc_sor_local_symmetric", "-pc_sor_local_forward", "-pc_sor_local_backward"};

    PetscCall(PetscObjectTypeCompare((PetscObject)ksp, KSPCG, &cg));
    PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCSOR, &sor));
    for (size_t k = 0; k < PETSC_STATIC_ARRAY_LENGTH(sweeps) && !chosen; k++)
      PetscCall(PetscOptionsHasName(NULL, ((PetscObject)ksp)->prefix, sweeps[k], &chosen));
    if (cg && sor && !chosen) PetscCall(PCSORSetSymmetric(pc, SOR_LOCAL_SYMMETRIC_SWEEP));
  }
  PetscCall(CheckMatType(cloth, pc));
  /* a norm is computed: honour the tolerance; -ksp_norm_type none keeps fixed sweeps */
  PetscCall(KSPGetNormType(ksp, &norm));
  if (norm != KSP_NORM_NONE) {
    PetscCall(KSPConvergedDefaultCreate(&ctx));
    PetscCall(KSPSetConvergenceTest(ksp, ConvergedTolerance, ctx, KSPConvergedDefaultDestroy));
  }
  PetscFunctionReturn(0);
}

/* The KSP's new matrix. A new size needs KSPReset, which also drops the viewers that
   KSPSetFromOptions made (-ksp_view, -ksp_view_pre, -ksp_view_final_residual, -ksp_converged_reason
   and the like: they printed nothing): the options are read again after it (the type, tolerances
   and everything else set on the KSP stay) */
PetscErrorCode ClothSystemSetOperators(Cloth cloth, KSP ksp, Mat A, PetscBool resized)
{
  PetscFunctionBegin;
  if (resized) {
    PetscCall(KSPReset(ksp));
    PetscCall(KSPSetFromOptions(ksp));
  }
  PetscCall(KSPSetOperators(ksp, A, A));
  PetscFunctionReturn(0);
}
