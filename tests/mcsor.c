static char help
  [] = "-pc_type hcmcsor on the cloth's implicit matrix: the solution PETSc's SOR gives, a symmetric sweep that is symmetric, one sweep per Richardson iteration on both of PETSc's paths.\n";
/* After 10 steps of a 16x16 hybrid cloth, on its implicit matrix A and a random right-hand side:
   1. Richardson + hcmcsor and Richardson + PETSc's SOR, both to rtol 1e-10, give the same x;
   2. the symmetric sweep is a symmetric operator: (u, B v) = (B u, v);
   3. k iterations with the residual computed (PCApply, one sweep from zero on the residual) and k
      fixed sweeps of -ksp_norm_type none (PCApplyRichardson) give the same iterate. */
#include <hycloth.h>
#include <petscksp.h>

/* KSPConvergedDefault under another name: with the default test itself, Richardson takes PCApplyRichardson's shortcut (fixed sweeps, no norms) */
static PetscErrorCode Converged(KSP ksp, PetscInt it, PetscReal rnorm, KSPConvergedReason *reason, void *ctx)
{
  PetscFunctionBegin;
  PetscCall(KSPConvergedDefault(ksp, it, rnorm, reason, ctx));
  PetscFunctionReturn(0);
}

static PetscErrorCode Solve(Mat A, Vec b, Vec x, const char pc_type[], KSPNormType norm, PetscInt maxit, PetscReal rtol, PetscBool symmetric, PetscInt *its)
{
  KSP ksp;
  PC  pc;

  PetscFunctionBegin;
  PetscCall(KSPCreate(PETSC_COMM_WORLD, &ksp));
  PetscCall(KSPSetOperators(ksp, A, A));
  PetscCall(KSPSetType(ksp, KSPRICHARDSON));
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PCSetType(pc, pc_type));
  if (symmetric) PetscCall(PetscOptionsSetValue(NULL, "-pc_hcmcsor_symmetric", "true"));
  PetscCall(KSPSetFromOptions(ksp));
  PetscCall(PetscOptionsClearValue(NULL, "-pc_hcmcsor_symmetric"));
  PetscCall(KSPSetNormType(ksp, norm));
  if (norm != KSP_NORM_NONE) {
    void *ctx;

    PetscCall(KSPConvergedDefaultCreate(&ctx));
    PetscCall(KSPSetConvergenceTest(ksp, Converged, ctx, KSPConvergedDefaultDestroy));
  }
  PetscCall(KSPSetTolerances(ksp, rtol, 0, PETSC_DEFAULT, maxit));
  PetscCall(VecSet(x, 0));
  PetscCall(KSPSolve(ksp, b, x));
  PetscCall(KSPGetIterationNumber(ksp, its));
  PetscCall(KSPDestroy(&ksp));
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  Cloth       cloth;
  Mat         A;
  Vec         b, x1, x2, u, v, Bu, Bv;
  PetscRandom rnd;
  PetscInt    its1, its2;
  PetscReal   diff, norm;
  PetscScalar ubv, vbu;

  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(PetscOptionsSetValue(NULL, "-hc_nx", "16"));
  PetscCall(PetscOptionsSetValue(NULL, "-hc_ny", "16"));
  PetscCall(PetscOptionsSetValue(NULL, "-hc_dt", "4e-3"));
  PetscCall(PetscOptionsSetValue(NULL, "-hc_output", "none"));
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  PetscCall(ClothSetFromOptions(cloth));
  PetscCall(ClothSetUp(cloth));
  for (int s = 0; s < 10; s++) PetscCall(ClothStep(cloth));
  PetscCall(ClothGetMatrix(cloth, &A));
  PetscCall(MatCreateVecs(A, &x1, &b));
  PetscCall(VecDuplicate(x1, &x2));
  PetscCall(PetscRandomCreate(PETSC_COMM_WORLD, &rnd));
  PetscCall(VecSetRandom(b, rnd));

  /* 1. the same solution as PETSc's SOR */
  PetscCall(Solve(A, b, x1, PCSOR, KSP_NORM_UNPRECONDITIONED, 20000, 1e-10, PETSC_FALSE, &its1));
  PetscCall(Solve(A, b, x2, "hcmcsor", KSP_NORM_UNPRECONDITIONED, 20000, 1e-10, PETSC_FALSE, &its2));
  PetscCall(VecAXPY(x2, -1, x1));
  PetscCall(VecNorm(x2, NORM_2, &diff));
  PetscCall(VecNorm(x1, NORM_2, &norm));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "to rtol 1e-10: sor %" PetscInt_FMT " iterations, hcmcsor %" PetscInt_FMT "; |x_hcmcsor - x_sor| / |x_sor| = %.2e\n",
                        its1, its2, (double)(diff / norm)));
  PetscCheck(its1 < 20000 && its2 < 20000 && diff < 1e-8 * norm, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "hcmcsor and sor disagree: %g", (double)(diff / norm));

  /* 2. the symmetric sweep is symmetric: one application from zero, on two random vectors */
  PetscCall(VecDuplicate(b, &u));
  PetscCall(VecDuplicate(b, &v));
  PetscCall(VecDuplicate(b, &Bu));
  PetscCall(VecDuplicate(b, &Bv));
  PetscCall(VecSetRandom(u, rnd));
  PetscCall(VecSetRandom(v, rnd));
  {
    KSP ksp;
    PC  pc;

    PetscCall(KSPCreate(PETSC_COMM_WORLD, &ksp));
    PetscCall(KSPSetOperators(ksp, A, A));
    PetscCall(KSPGetPC(ksp, &pc));
    PetscCall(PCSetType(pc, "hcmcsor"));
    PetscCall(PetscOptionsSetValue(NULL, "-pc_hcmcsor_symmetric", "true"));
    PetscCall(PetscOptionsSetValue(NULL, "-pc_hcmcsor_omega", "1.4"));
    PetscCall(PCSetFromOptions(pc));
    PetscCall(PetscOptionsClearValue(NULL, "-pc_hcmcsor_symmetric"));
    PetscCall(PetscOptionsClearValue(NULL, "-pc_hcmcsor_omega"));
    PetscCall(PCSetUp(pc));
    PetscCall(PCApply(pc, u, Bu));
    PetscCall(PCApply(pc, v, Bv));
    PetscCall(VecDot(u, Bv, &ubv));
    PetscCall(VecDot(v, Bu, &vbu));
    PetscCall(KSPDestroy(&ksp));
  }
  PetscCall(
    PetscPrintf(PETSC_COMM_WORLD, "symmetric sweep, omega 1.4: (u, B v) = %.15e, (v, B u) = %.15e\n", (double)PetscRealPart(ubv), (double)PetscRealPart(vbu)));
  PetscCheck(PetscAbsScalar(ubv - vbu) < 1e-12 * PetscAbsScalar(ubv), PETSC_COMM_WORLD, PETSC_ERR_PLIB, "the symmetric sweep is not symmetric");

  /* 3. one sweep per iteration on both of PETSc's Richardson paths */
  PetscCall(Solve(A, b, x1, "hcmcsor", KSP_NORM_UNPRECONDITIONED, 7, 1e-30, PETSC_FALSE, &its1));
  PetscCall(Solve(A, b, x2, "hcmcsor", KSP_NORM_NONE, 7, 1e-30, PETSC_FALSE, &its2));
  PetscCall(VecAXPY(x2, -1, x1));
  PetscCall(VecNorm(x2, NORM_2, &diff));
  PetscCall(VecNorm(x1, NORM_2, &norm));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "7 iterations with residuals vs 7 fixed sweeps: relative difference %.2e\n", (double)(diff / norm)));
  PetscCheck(its1 == 7 && its2 == 7 && diff < 1e-12 * norm, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "the two Richardson paths differ");

  PetscCall(VecDestroy(&b));
  PetscCall(VecDestroy(&x1));
  PetscCall(VecDestroy(&x2));
  PetscCall(VecDestroy(&u));
  PetscCall(VecDestroy(&v));
  PetscCall(VecDestroy(&Bu));
  PetscCall(VecDestroy(&Bv));
  PetscCall(PetscRandomDestroy(&rnd));
  PetscCall(ClothDestroy(&cloth));
  PetscCall(PetscFinalize());
  return 0;
}
