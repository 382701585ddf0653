/* The implicit system of the semi-implicit step (METHOD.md eq. 5), over the implicit particles only:
     (M - h^2 df/dx - h df/dv) dv = h f + h^2 (df/dx) v
   with only the implicit springs in df/dx and df/dv. Rows are 3x3 blocks, one per implicit
   particle, numbered contiguously per rank (ClothEvaluateCriterion). Explicit particles never
   reach the KSP: their update dv = h f/m is exact for their diagonal rows. The matrix is rebuilt,
   with exact preallocation, only when the set of implicit springs changes. */
#include "clothimpl.h"

/* KSPConvergedDefault under another name: Richardson+SOR takes a shortcut that runs -ksp_max_it
   sweeps and ignores -ksp_rtol whenever the convergence test is the default one (DESIGN.md) */
static PetscErrorCode ConvergedTolerance(KSP ksp, PetscInt it, PetscReal rnorm, KSPConvergedReason *reason, void *ctx)
{
  PetscFunctionBegin;
  PetscCall(KSPConvergedDefault(ksp, it, rnorm, reason, ctx));
  PetscFunctionReturn(0);
}

/* The integrator's default solver, then the user's flags */
PetscErrorCode ClothSystemConfigureKSP(Cloth cloth, KSP ksp)
{
  PC          pc;
  KSPNormType norm;
  void       *ctx;

  PetscFunctionBegin;
  PetscCall(KSPGetPC(ksp, &pc));
  if (cloth->integrator == CLOTH_HYBRID) {
    /* the paper: SOR sweeps from the explicit guess; the norm is computed so that -ksp_rtol
       holds and the iteration count is real (-ksp_norm_type none gives fixed sweeps) */
    PetscCall(KSPSetType(ksp, KSPRICHARDSON));
    PetscCall(KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED));
    PetscCall(PCSetType(pc, PCSOR));
    PetscCall(PCSORSetSymmetric(pc, SOR_LOCAL_FORWARD_SWEEP));
    PetscCall(KSPSetTolerances(ksp, 1e-6, PETSC_DEFAULT, PETSC_DEFAULT, 2000));
  } else {
    PetscCall(KSPSetType(ksp, KSPCG));
    PetscCall(PCSetType(pc, PCJACOBI));
    PetscCall(KSPSetTolerances(ksp, 1e-6, PETSC_DEFAULT, PETSC_DEFAULT, 10000));
  }
  PetscCall(KSPSetInitialGuessNonzero(ksp, cloth->explicit_guess));
  PetscCall(KSPSetFromOptions(ksp));
  {
    /* CG needs a symmetric preconditioner: the hybrid's forward SOR sweep is not, so with -ksp_type cg
       and no sweep chosen by the user, sweep symmetrically */
    PetscBool cg, sor, chosen = PETSC_FALSE;
    const char *sweeps[] = {"-pc_sor_symmetric", "-pc_sor_forward", "-pc_sor_backward", "-pc_sor_local_symmetric", "-pc_sor_local_forward", "-pc_sor_local_backward"};

    PetscCall(PetscObjectTypeCompare((PetscObject)ksp, KSPCG, &cg));
    PetscCall(PetscObjectTypeCompare((PetscObject)pc, PCSOR, &sor));
    for (size_t k = 0; k < PETSC_STATIC_ARRAY_LENGTH(sweeps) && !chosen; k++) PetscCall(PetscOptionsHasName(NULL, NULL, sweeps[k], &chosen));
    if (cg && sor && !chosen) PetscCall(PCSORSetSymmetric(pc, SOR_LOCAL_SYMMETRIC_SWEEP));
  }
  /* a norm is computed: honour the tolerance; -ksp_norm_type none keeps fixed sweeps */
  PetscCall(KSPGetNormType(ksp, &norm));
  if (norm != KSP_NORM_NONE) {
    PetscCall(KSPConvergedDefaultCreate(&ctx));
    PetscCall(KSPSetConvergenceTest(ksp, ConvergedTolerance, ctx, KSPConvergedDefaultDestroy));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSystemCreateKSP(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(KSPCreate(PetscObjectComm((PetscObject)cloth), &cloth->ksp));
  PetscCall(ClothSystemConfigureKSP(cloth, cloth->ksp));
  PetscFunctionReturn(0);
}

/* A new matrix for this step's implicit springs, preallocated exactly from them, and the block
   rows each spring adds into */
static PetscErrorCode CreateMatrix(Cloth cloth)
{
  const PetscInt nl = cloth->nlocal, n = cloth->nrows_local;
  PetscInt      *dnnz, *onnz, *dnnzu, *onnzu, *fill, rstart, nblk;
  PetscBool      inode_set, sbaij, aij;

  PetscFunctionBegin;
  PetscCall(MatDestroy(&cloth->A));
  PetscCall(VecDestroy(&cloth->b));
  PetscCall(VecDestroy(&cloth->dv));
  PetscCall(VecDestroy(&cloth->r));
  PetscCall(PetscFree(cloth->blk_ptr));
  PetscCall(PetscFree3(cloth->blk_col, cloth->slot, cloth->blk_val));
  PetscCall(PetscFree(cloth->aij_pos));
  cloth->aij_mapped = PETSC_FALSE;
  PetscCall(PetscCalloc5(n, &dnnz, n, &onnz, n, &dnnzu, n, &onnzu, n, &fill));
  PetscCallMPI(MPI_Scan(&n, &rstart, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  rstart -= n;
  for (PetscInt l = 0; l < nl; l++)
    if (cloth->row[l] >= 0) dnnz[cloth->row[l] - rstart] = dnnzu[cloth->row[l] - rstart] = 1;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!cloth->springs.implicit[s] || cloth->row[cloth->springs.ends[2 * s]] < 0 || cloth->row[cloth->springs.ends[2 * s + 1]] < 0) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e], q = cloth->springs.ends[2 * s + 1 - e];
      const PetscInt k = cloth->row[p] - rstart, upper = cloth->row[q] > cloth->row[p]; /* sbaij keeps the upper triangle */

      if (p >= nl) continue;
      if (q < nl) {
        dnnz[k]++;
        dnnzu[k] += upper;
      } else {
        onnz[k]++;
        onnzu[k] += upper;
      }
    }
  }

  /* block rows: the diagonal block first, then one block per implicit spring at the particle */
  PetscCall(PetscMalloc1(n + 1, &cloth->blk_ptr));
  cloth->blk_ptr[0] = 0;
  for (PetscInt k = 0; k < n; k++) cloth->blk_ptr[k + 1] = cloth->blk_ptr[k] + dnnz[k] + onnz[k];
  nblk = cloth->blk_ptr[n];
  PetscCall(PetscMalloc3(nblk, &cloth->blk_col, 4 * cloth->springs.n, &cloth->slot, 9 * nblk, &cloth->blk_val));
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt r = cloth->row[l];

    if (r < 0) continue;
    cloth->blk_col[cloth->blk_ptr[r - rstart]] = r;
    fill[r - rstart]                           = 1;
  }
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e], q = cloth->springs.ends[2 * s + 1 - e];
      const PetscInt rp = cloth->row[p], rq = cloth->row[q];

      cloth->slot[4 * s + 2 * e] = cloth->slot[4 * s + 2 * e + 1] = -1;
      if (!cloth->springs.implicit[s] || p >= nl || rp < 0) continue;
      cloth->slot[4 * s + 2 * e] = cloth->blk_ptr[rp - rstart];
      if (rq < 0) continue;
      cloth->slot[4 * s + 2 * e + 1]                                    = cloth->blk_ptr[rp - rstart] + fill[rp - rstart];
      cloth->blk_col[cloth->blk_ptr[rp - rstart] + fill[rp - rstart]++] = rq;
    }
  }

  PetscCall(MatCreate(PetscObjectComm((PetscObject)cloth), &cloth->A));
  PetscCall(MatSetSizes(cloth->A, 3 * n, 3 * n, PETSC_DETERMINE, PETSC_DETERMINE));
  PetscCall(MatSetBlockSize(cloth->A, 3));
  PetscCall(MatSetType(cloth->A, MATAIJ));
  PetscCall(MatSetFromOptions(cloth->A));
  PetscCall(MatXAIJSetPreallocation(cloth->A, 3, dnnz, onnz, dnnzu, onnzu));
  /* inode AIJ MatMult is much slower on these 3x3 blocks (DESIGN.md); -mat_no_inode false restores it */
  PetscCall(PetscOptionsHasName(NULL, NULL, "-mat_no_inode", &inode_set));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)cloth->A, &aij, MATSEQAIJ, MATMPIAIJ, ""));
  if (aij && !inode_set) PetscCall(MatSetOption(cloth->A, MAT_USE_INODES, PETSC_FALSE));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)cloth->A, &sbaij, MATSEQSBAIJ, MATMPISBAIJ, ""));
  if (sbaij) PetscCall(MatSetOption(cloth->A, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE)); /* it keeps the upper half */
  PetscCall(MatSetOption(cloth->A, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
  /* every block is symmetric, so column-oriented input lets each block be 9 contiguous values */
  PetscCall(MatSetOption(cloth->A, MAT_ROW_ORIENTED, PETSC_FALSE));
  PetscCall(MatSetOption(cloth->A, MAT_SYMMETRIC, PETSC_TRUE));
  PetscCall(MatCreateVecs(cloth->A, &cloth->dv, &cloth->b));
  PetscCall(VecDuplicate(cloth->b, &cloth->r));
  PetscCall(KSPReset(cloth->ksp)); /* the size changes; type and options stay */
  PetscCall(KSPSetOperators(cloth->ksp, cloth->A, cloth->A));
  PetscCall(PetscFree5(dnnz, onnz, dnnzu, onnzu, fill));
  PetscFunctionReturn(0);
}

/* A stretched structural spring that this step's velocity takes past its rest length into
   compression: its Jacobian is the compressed one, -kc u u^T, not the stretched k's. The force has
   a kink at the rest length, and the tangent of the side the step starts on (k, ten times softer
   by default) lets the step compress the spring as if it were soft, then counts its energy with
   kc: a pin dragged along its row at 10 m/s gained 0.2% of the cloth's energy scale in one step of
   1 ms that way (tests/test_stability.py). */
static void CompressionAhead(const PetscReal xa[3], const PetscReal xb[3], const PetscReal va[3], const PetscReal vb[3], PetscReal rest, PetscReal h, const ClothSpringMaterial *m, PetscReal Jx[9])
{
  const PetscReal d[3] = {xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]};
  const PetscReal l    = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  PetscReal       u[3], vrel = 0;

  if (l < rest || l == 0 || m->kc <= m->k) return;
  for (int i = 0; i < 3; i++) {
    u[i] = d[i] / l;
    vrel += (va[i] - vb[i]) * u[i];
  }
  if (l + h * vrel >= rest) return;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) Jx[3 * i + j] = -m->kc * u[i] * u[j];
}

/* The system linearised at the state (X, V) with the forces f there. The paper's step (newton
   false) linearises at the step's start, b = h f + h^2 (df/dx) V; a Newton iteration (newton.c)
   at its iterate's end state X = x + h (v + W), V = v + W, where dv = W + (the correction):
     b = h f - h^2 (df/dx) W - h (df/dv) W. */
static PetscErrorCode Assemble(Cloth cloth, Vec X, Vec V, const PetscScalar *f, Vec W, PetscBool newton)
{
  const PetscInt     nl = cloth->nlocal;
  const PetscReal    h  = cloth->dt, wx = newton ? -1 : 1, wv = newton ? -1 : 0;
  Vec                Xl, Vl, Wl;
  const PetscScalar *x, *v, *w;
  PetscScalar       *b, *val;
  PetscInt           rstart, n;
  PetscBool          filled, effects;
  PetscReal         *EJx = NULL, *EJv = NULL;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Assembly, cloth, 0, 0, 0));
  if (cloth->pattern_changed) PetscCall(CreateMatrix(cloth));
  n   = cloth->nrows_local;
  val = cloth->blk_val;
  PetscCall(PetscArrayzero(val, 9 * cloth->blk_ptr[n]));
  PetscCall(VecGetOwnershipRange(cloth->b, &rstart, NULL));
  rstart /= 3;
  PetscCall(VecGhostGetLocalForm(X, &Xl));
  PetscCall(VecGhostGetLocalForm(V, &Vl));
  PetscCall(VecGhostGetLocalForm(W, &Wl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(Vl, &v));
  PetscCall(VecGetArrayRead(Wl, &w));
  PetscCall(VecGetArray(cloth->b, &b));
  PetscCall(ClothEffectsHaveJacobian(cloth, &effects));
  if (effects) {
    PetscCall(PetscCalloc2(9 * nl, &EJx, 9 * nl, &EJv));
    PetscCall(ClothEffectsAddJacobian(cloth, x, v, EJx, EJv));
  }
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt r = cloth->row[l] - rstart;

    if (cloth->row[l] < 0) continue;
    for (PetscInt c = 0; c < 3; c++) {
      val[9 * cloth->blk_ptr[r] + 4 * c] = cloth->mass[l];
      b[3 * r + c]                       = h * f[3 * l + c];
    }
    /* an effect's own blocks go in with the particle's springs: implicit rows only */
    if (effects && cloth->implicit_particle[l]) {
      for (PetscInt i = 0; i < 9; i++) val[9 * cloth->blk_ptr[r] + i] -= h * h * EJx[9 * l + i] + h * EJv[9 * l + i];
      for (PetscInt i = 0; i < 3; i++)
        for (PetscInt j = 0; j < 3; j++) b[3 * r + i] += (wx * h * h * EJx[9 * l + 3 * i + j] + wv * h * EJv[9 * l + 3 * i + j]) * w[3 * l + j];
    }
  }
  if (effects) PetscCall(PetscFree2(EJx, EJv));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], bb = cloth->springs.ends[2 * s + 1];
    PetscReal      fa[3], Jx[9], Jv[9], off[9], dw[3];

    if (!cloth->springs.implicit[s]) continue;
    ClothSpringEval(&x[3 * a], &x[3 * bb], &v[3 * a], &v[3 * bb], cloth->springs.rest[s], cloth->springs.family[s], ClothSpringMaterialOf(cloth, s), fa, Jx, Jv);
    if (cloth->springs.family[s] == CLOTH_STRUCTURAL && !newton) CompressionAhead(&x[3 * a], &x[3 * bb], &v[3 * a], &v[3 * bb], cloth->springs.rest[s], h, ClothSpringMaterialOf(cloth, s), Jx);
    for (PetscInt i = 0; i < 9; i++) off[i] = h * h * Jx[i] + h * Jv[i];
    for (PetscInt c = 0; c < 3; c++) dw[c] = w[3 * a + c] - w[3 * bb + c];
    /* the same blocks serve both ends: df_b/dx_b = df_a/dx_a, df_b/dx_a = -df_a/dx_a */
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt  p = e ? bb : a, diag = cloth->slot[4 * s + 2 * e], offd = cloth->slot[4 * s + 2 * e + 1];
      const PetscReal sign = e ? -1 : 1;

      if (diag < 0) continue;
      for (PetscInt i = 0; i < 9; i++) val[9 * diag + i] -= off[i];
      if (offd >= 0)
        for (PetscInt i = 0; i < 9; i++) val[9 * offd + i] += off[i];
      for (PetscInt i = 0; i < 3; i++)
        for (PetscInt j = 0; j < 3; j++) b[3 * (cloth->row[p] - rstart) + i] += sign * (wx * h * h * Jx[3 * i + j] + wv * h * Jv[3 * i + j]) * dw[j];
    }
  }
  if (cloth->ncontacts) PetscCall(ClothContactFilter(cloth, val, b, rstart));
  PetscCall(VecRestoreArray(cloth->b, &b));
  PetscCall(VecRestoreArrayRead(Wl, &w));
  PetscCall(VecRestoreArrayRead(Vl, &v));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(W, &Wl));
  PetscCall(VecGhostRestoreLocalForm(V, &Vl));
  PetscCall(VecGhostRestoreLocalForm(X, &Xl));
  PetscCall(ClothAIJFill(cloth, &filled));
  if (!filled) {
    for (PetscInt k = 0; k < n; k++) {
      const PetscInt r = rstart + k, len = cloth->blk_ptr[k + 1] - cloth->blk_ptr[k];

      PetscCall(MatSetValuesBlocked(cloth->A, 1, &r, len, &cloth->blk_col[cloth->blk_ptr[k]], &val[9 * cloth->blk_ptr[k]], INSERT_VALUES));
    }
    PetscCall(MatAssemblyBegin(cloth->A, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(cloth->A, MAT_FINAL_ASSEMBLY));
    if (cloth->pattern_changed && cloth->aij_fill) PetscCall(ClothAIJMapCreate(cloth));
  }
  PetscCall(PetscLogEventEnd(CLOTH_Assembly, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* |b - A dv| of the current dv */
static PetscErrorCode ResidualNorm(Cloth cloth, PetscReal *rnorm)
{
  PetscFunctionBegin;
  PetscCall(MatMult(cloth->A, cloth->dv, cloth->r));
  PetscCall(VecAYPX(cloth->r, -1.0, cloth->b));
  PetscCall(VecNorm(cloth->r, NORM_2, rnorm));
  PetscFunctionReturn(0);
}

/* -hc_ksp_fallback cg: a solve that failed (the hybrid's Richardson + SOR cannot converge once
   h^2 k / m is in the thousands, docs/stability.md, finding 1) is taken on from its last iterate by
   CG with symmetric SOR on the whole system, to the main KSP's rtol in the true residual. Its
   options prefix is hc_fallback_ (-hc_fallback_ksp_max_it, ...). The first fallback of a run says
   so on stdout, once. */
static PetscErrorCode SolveFallback(Cloth cloth, KSPConvergedReason *reason)
{
  PetscReal rtol, abstol;
  PetscInt  its;
  PC        pc;

  PetscFunctionBegin;
  if (!cloth->ksp_fallback_ksp) {
    PetscCall(KSPCreate(PetscObjectComm((PetscObject)cloth), &cloth->ksp_fallback_ksp));
    PetscCall(KSPSetOptionsPrefix(cloth->ksp_fallback_ksp, "hc_fallback_"));
    PetscCall(KSPSetType(cloth->ksp_fallback_ksp, KSPCG));
    PetscCall(KSPGetPC(cloth->ksp_fallback_ksp, &pc));
    PetscCall(PCSetType(pc, PCSOR));
    PetscCall(PCSORSetSymmetric(pc, SOR_LOCAL_SYMMETRIC_SWEEP));
    PetscCall(KSPGetTolerances(cloth->ksp, &rtol, &abstol, NULL, NULL));
    PetscCall(KSPSetTolerances(cloth->ksp_fallback_ksp, rtol, abstol, PETSC_DEFAULT, 10000));
    PetscCall(KSPSetNormType(cloth->ksp_fallback_ksp, KSP_NORM_UNPRECONDITIONED));
    PetscCall(KSPSetInitialGuessNonzero(cloth->ksp_fallback_ksp, PETSC_TRUE));
    PetscCall(KSPSetFromOptions(cloth->ksp_fallback_ksp));
    PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "NOTE: step %" PetscInt_FMT " (t = %g): the linear solve did not converge (%s after %" PetscInt_FMT " iterations); CG with symmetric SOR takes it on (-hc_ksp_fallback cg), here and in every step it happens again (stats ksp_fallbacks). For such a scene -ksp_type cg saves the failed iterations\n", cloth->step + 1, (double)cloth->time, KSPConvergedReasons[*reason], cloth->stats.ksp_iterations));
  }
  PetscCall(KSPSetOperators(cloth->ksp_fallback_ksp, cloth->A, cloth->A));
  PetscCall(KSPSolve(cloth->ksp_fallback_ksp, cloth->b, cloth->dv));
  PetscCall(KSPGetIterationNumber(cloth->ksp_fallback_ksp, &its));
  PetscCall(KSPGetConvergedReason(cloth->ksp_fallback_ksp, reason));
  cloth->stats.ksp_iterations += its;
  cloth->stats.ksp_fallbacks++;
  PetscFunctionReturn(0);
}

/* Solve for the implicit particles' dv, the system linearised at (X, V) with forces F there (see
   Assemble for W and newton). DV holds, on owned particles, the initial guess on entry (the explicit
   update h f/m, the paper's, or a Newton iterate) and the solution on the implicit rows on exit. */
PetscErrorCode ClothSystemSolveAt(Cloth cloth, Vec X, Vec V, Vec F, Vec W, PetscBool newton, Vec DV)
{
  const PetscScalar *f, *sol;
  PetscScalar       *dvel, *guess;
  PetscInt           rstart;
  PetscReal          bnorm, rnorm;
  KSPConvergedReason reason;

  PetscFunctionBegin;
  PetscCall(VecGetArrayRead(F, &f));
  PetscCall(Assemble(cloth, X, V, f, W, newton));
  PetscCall(VecRestoreArrayRead(F, &f));
  PetscCall(VecGetOwnershipRange(cloth->dv, &rstart, NULL));
  rstart /= 3;
  PetscCall(VecGetArray(DV, &dvel));
  PetscCall(VecGetArray(cloth->dv, &guess));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->row[l] >= 0)
      for (PetscInt c = 0; c < 3; c++) guess[3 * (cloth->row[l] - rstart) + c] = dvel[3 * l + c];
  PetscCall(VecRestoreArray(cloth->dv, &guess));

  PetscCall(PetscLogEventBegin(CLOTH_Solve, cloth, 0, 0, 0));
  PetscCall(VecNorm(cloth->b, NORM_2, &bnorm));
  if (cloth->explicit_guess) {
    /* where h^2 k/m is large the explicit update can be a far worse guess than none (its residual
       thousands of times |b|, which also trips the divergence test): then start from zero */
    PetscCall(ResidualNorm(cloth, &rnorm));
    if (rnorm > bnorm) PetscCall(VecSet(cloth->dv, 0));
  }
  if (cloth->local_solve) {
    PetscCall(ClothSubregionSolve(cloth));
    reason = cloth->stats.ksp_reason;
  } else {
    PetscCall(KSPSolve(cloth->ksp, cloth->b, cloth->dv));
    PetscCall(KSPGetIterationNumber(cloth->ksp, &cloth->stats.ksp_iterations));
    PetscCall(KSPGetConvergedReason(cloth->ksp, &reason));
  }
  if (reason < 0 && cloth->ksp_fallback) PetscCall(SolveFallback(cloth, &reason));
  /* the true residual, whatever norm the KSP used (none, for fixed SOR sweeps) */
  PetscCall(ResidualNorm(cloth, &rnorm));
  PetscCall(PetscLogEventEnd(CLOTH_Solve, cloth, 0, 0, 0));
  cloth->stats.ksp_reason   = reason;
  cloth->stats.ksp_residual = bnorm > 0 ? rnorm / bnorm : rnorm;
  if (reason < 0) {
    PetscCheck(!cloth->ksp_fail_error, PetscObjectComm((PetscObject)cloth), PETSC_ERR_NOT_CONVERGED, "Step %" PetscInt_FMT " (t = %g): the linear solve failed, %s after %" PetscInt_FMT " iterations, relative residual %g%s. Raise -ksp_max_it, change -ksp_type/-pc_type, lower -hc_dt, or pass -hc_ksp_fail warn to go on", cloth->step + 1, (double)cloth->time, KSPConvergedReasons[reason], cloth->stats.ksp_iterations, (double)cloth->stats.ksp_residual, cloth->ksp_fallback ? " (with the CG fallback)" : "");
    PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "WARNING: step %" PetscInt_FMT " (t = %g): linear solve %s after %" PetscInt_FMT " iterations, relative residual %g; going on (-hc_ksp_fail warn)\n", cloth->step + 1, (double)cloth->time, KSPConvergedReasons[reason], cloth->stats.ksp_iterations, (double)cloth->stats.ksp_residual));
  }
  PetscCall(VecGetArrayRead(cloth->dv, &sol));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->row[l] >= 0)
      for (PetscInt c = 0; c < 3; c++) dvel[3 * l + c] = sol[3 * (cloth->row[l] - rstart) + c];
  PetscCall(VecRestoreArrayRead(cloth->dv, &sol));
  PetscCall(VecRestoreArray(DV, &dvel));
  PetscCall(ClothContactEnforce(cloth, DV));
  /* the step's further solves (Newton iterations, contacts) have the same implicit springs: they
     refill this matrix, and the subregions' */
  cloth->pattern_changed = PETSC_FALSE;
  PetscFunctionReturn(0);
}

/* The paper's step: linearised at the step's start */
PetscErrorCode ClothSystemSolve(Cloth cloth, Vec DV)
{
  PetscFunctionBegin;
  PetscCall(ClothSystemSolveAt(cloth, cloth->X, cloth->V, cloth->F, cloth->V, PETSC_FALSE, DV));
  PetscFunctionReturn(0);
}
