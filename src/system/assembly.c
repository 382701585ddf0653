/* Assembly of the implicit system (METHOD.md eq. 5), over the implicit particles only:
     (M - h^2 df/dx - h df/dv) dv = h f + h^2 (df/dx) v
   with only the implicit springs in df/dx and df/dv. Rows are 3x3 blocks, numbered contiguously
   per rank (split/split.c). Explicit particles never reach the KSP: their update dv = h f/m is
   exact for their diagonal rows. The matrix is made for a pattern (split.c, -hc_system_pattern),
   which may hold more rows and springs than this step's implicit ones: its other rows are inert
   (m dv = 0, solved from dv = 0, so their residual is exactly zero and no KSP moves them) and its
   explicit springs' blocks are zero, so every sum a sweep or a product makes over them gains only
   exact zeros. Each step refills the values; a new matrix is made, preallocated exactly, only for a
   new pattern (counted: ClothPrealloc). */
#include "system.h"
#include "split/split.h"
#include "contact/contact.h"
#include "effects/effect.h"
#include "model/model.h"

/* A new matrix for the split's new pattern (split.c), preallocated exactly from it, and the block
   rows each spring of the pattern adds into */
static PetscErrorCode CreateMatrix(Cloth cloth)
{
  const ClothSplit split = cloth->split;
  const PetscInt   nl = cloth->nlocal, n = split->npattern_local, ns = cloth->springs.n;
  PetscInt        *dnnz, *onnz, *dnnzu, *onnzu, *fill, rstart, nblk, *pslot;
  PetscBool        inode_set, sbaij, aij;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Prealloc, cloth, 0, 0, 0));
  cloth->system->npreallocs++;
  PetscCall(MatDestroy(&cloth->system->A));
  PetscCall(VecDestroy(&cloth->system->b));
  PetscCall(VecDestroy(&cloth->system->dv));
  PetscCall(VecDestroy(&cloth->system->r));
  PetscCall(PetscFree(cloth->system->blk_ptr));
  PetscCall(PetscFree3(cloth->system->blk_col, cloth->system->slot, cloth->system->blk_val));
  PetscCall(PetscFree(cloth->system->aij_pos));
  cloth->system->aij_mapped = PETSC_FALSE;
  PetscCall(PetscCalloc5(n, &dnnz, n, &onnz, n, &dnnzu, n, &onnzu, n, &fill));
  PetscCallMPI(MPI_Scan(&n, &rstart, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  rstart -= n;
  for (PetscInt l = 0; l < nl; l++)
    if (split->prow[l] >= 0) dnnz[split->prow[l] - rstart] = dnnzu[split->prow[l] - rstart] = 1;
  for (PetscInt s = 0; s < ns; s++) {
    if (!split->pspring[s] || split->prow[cloth->springs.ends[2 * s]] < 0 || split->prow[cloth->springs.ends[2 * s + 1]] < 0) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e], q = cloth->springs.ends[2 * s + 1 - e];
      const PetscInt k = split->prow[p] - rstart, upper = split->prow[q] > split->prow[p]; /* sbaij keeps the upper triangle */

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

  /* block rows: the diagonal block first, then one block per spring of the pattern at the particle */
  PetscCall(PetscMalloc1(n + 1, &cloth->system->blk_ptr));
  cloth->system->blk_ptr[0] = 0;
  for (PetscInt k = 0; k < n; k++) cloth->system->blk_ptr[k + 1] = cloth->system->blk_ptr[k] + dnnz[k] + onnz[k];
  nblk = cloth->system->blk_ptr[n];
  PetscCall(PetscMalloc3(nblk, &cloth->system->blk_col, 8 * ns, &cloth->system->slot, 9 * nblk, &cloth->system->blk_val));
  pslot = cloth->system->pslot = cloth->system->slot + 4 * ns;
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt r = split->prow[l];

    if (r < 0) continue;
    cloth->system->blk_col[cloth->system->blk_ptr[r - rstart]] = r;
    fill[r - rstart]                                           = 1;
  }
  for (PetscInt s = 0; s < ns; s++) {
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e], q = cloth->springs.ends[2 * s + 1 - e];
      const PetscInt rp = split->prow[p], rq = split->prow[q];

      pslot[4 * s + 2 * e] = pslot[4 * s + 2 * e + 1] = -1;
      if (!split->pspring[s] || p >= nl || rp < 0) continue;
      pslot[4 * s + 2 * e] = cloth->system->blk_ptr[rp - rstart];
      if (rq < 0) continue;
      pslot[4 * s + 2 * e + 1]                                                          = cloth->system->blk_ptr[rp - rstart] + fill[rp - rstart];
      cloth->system->blk_col[cloth->system->blk_ptr[rp - rstart] + fill[rp - rstart]++] = rq;
    }
  }

  PetscCall(MatCreate(PetscObjectComm((PetscObject)cloth), &cloth->system->A));
  PetscCall(MatSetSizes(cloth->system->A, 3 * n, 3 * n, PETSC_DETERMINE, PETSC_DETERMINE));
  PetscCall(MatSetBlockSize(cloth->system->A, 3));
  PetscCall(MatSetType(cloth->system->A, MATAIJ));
  PetscCall(MatSetOptionsPrefix(cloth->system->A, ((PetscObject)cloth)->prefix)); /* -mat_type and the rest, the cloth's */
  PetscCall(MatSetFromOptions(cloth->system->A));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)cloth->system->A, &aij, MATSEQAIJ, MATMPIAIJ, ""));
  if (aij && cloth->system->aij_fill) PetscCall(ClothAIJCreate(cloth)); /* the pattern's arrays at once (aijfill.c) */
  else PetscCall(MatXAIJSetPreallocation(cloth->system->A, 3, dnnz, onnz, dnnzu, onnzu));
  /* inode AIJ MatMult is much slower on these 3x3 blocks (DESIGN.md); -mat_no_inode false restores it */
  PetscCall(PetscOptionsHasName(NULL, ((PetscObject)cloth)->prefix, "-mat_no_inode", &inode_set));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)cloth->system->A, &aij, MATSEQAIJ, MATMPIAIJ, ""));
  if (aij && !inode_set) PetscCall(MatSetOption(cloth->system->A, MAT_USE_INODES, PETSC_FALSE));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)cloth->system->A, &sbaij, MATSEQSBAIJ, MATMPISBAIJ, ""));
  if (sbaij) PetscCall(MatSetOption(cloth->system->A, MAT_IGNORE_LOWER_TRIANGULAR, PETSC_TRUE)); /* it keeps the upper half */
  PetscCall(MatSetOption(cloth->system->A, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
  /* the explicit springs' blocks are zeros the pattern keeps: MAT_IGNORE_ZERO_ENTRIES stays off (its default; BAIJ refuses the option) */
  /* every block is symmetric, so column-oriented input lets each block be 9 contiguous values */
  PetscCall(MatSetOption(cloth->system->A, MAT_ROW_ORIENTED, PETSC_FALSE));
  PetscCall(MatSetOption(cloth->system->A, MAT_SYMMETRIC, PETSC_TRUE)); /* every block is (tests/test_solver_policy.py) */
  PetscCall(MatCreateVecs(cloth->system->A, &cloth->system->dv, &cloth->system->b));
  PetscCall(ClothSystemComposeRowKeys(cloth)); /* -pc_type hcmcsor colours the rows by them (mcsor.c) */
  PetscCall(VecDuplicate(cloth->system->b, &cloth->system->r));
  PetscCall(ClothSystemSetOperators(cloth, cloth->system->ksp, cloth->system->A, PETSC_TRUE));                                     /* the size changes */
  if (cloth->system->ksp_stiff) PetscCall(ClothSystemSetOperators(cloth, cloth->system->ksp_stiff, cloth->system->A, PETSC_TRUE)); /* policy.c */
  PetscCall(PetscFree5(dnnz, onnz, dnnzu, onnzu, fill));
  PetscCall(PetscLogEventEnd(CLOTH_Prealloc, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* This step's slots: the pattern's, for the springs that are implicit now */
static void StepSlots(Cloth cloth)
{
  const PetscInt *pslot = cloth->system->pslot;
  PetscInt       *slot  = cloth->system->slot;

  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscBool on = cloth->split->implicit[s];

    for (PetscInt i = 4 * s; i < 4 * s + 4; i++) slot[i] = on ? pslot[i] : -1;
  }
}

/* The system linearised at the state (X, V) with the forces f there. The paper's step (newton
   false) linearises at the step's start, b = h f + h^2 (df/dx) V; a Newton iteration (newton.c)
   at its iterate's end state X = x + h (v + W), V = v + W, where dv = W + (the correction):
     b = h f - h^2 (df/dx) W - h (df/dv) W. */
PetscErrorCode ClothSystemAssemble(Cloth cloth, Vec X, Vec V, const PetscScalar *f, Vec W, PetscBool newton)
{
  const PetscInt     nl = cloth->nlocal;
  const PetscReal    h = cloth->dt, wx = newton ? -1 : 1, wv = newton ? -1 : 0;
  Vec                Xl, Vl, Wl;
  const PetscScalar *x, *v, *w;
  PetscScalar       *b, *val, *dv;
  PetscInt           rstart, n;
  PetscBool          filled, effects, created;
  PetscReal         *EJx = NULL, *EJv = NULL;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Assembly, cloth, 0, 0, 0));
  created = (PetscBool)(!cloth->system->A || cloth->split->rebuild);
  if (created) PetscCall(CreateMatrix(cloth));
  cloth->split->rebuild = PETSC_FALSE;
  if (created || cloth->split->pattern_changed) StepSlots(cloth);
  n   = cloth->split->npattern_local;
  val = cloth->system->blk_val;
  PetscCall(PetscArrayzero(val, 9 * cloth->system->blk_ptr[n]));
  PetscCall(VecGetOwnershipRange(cloth->system->b, &rstart, NULL));
  rstart /= 3;
  PetscCall(VecGhostGetLocalForm(X, &Xl));
  PetscCall(VecGhostGetLocalForm(V, &Vl));
  PetscCall(VecGhostGetLocalForm(W, &Wl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(Vl, &v));
  PetscCall(VecGetArrayRead(Wl, &w));
  PetscCall(VecGetArray(cloth->system->b, &b));
  PetscCall(ClothEffectsHaveJacobian(cloth, &effects));
  if (effects) {
    PetscCall(PetscCalloc2(9 * nl, &EJx, 9 * nl, &EJv));
    PetscCall(ClothEffectsAddJacobian(cloth, x, v, EJx, EJv));
  }
  PetscCall(VecGetArray(cloth->system->dv, &dv));
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt r = cloth->split->prow[l] - rstart;

    if (cloth->split->prow[l] < 0) continue;
    /* a row of the pattern whose particle is not in this step's system is inert: m dv = 0, from dv = 0 */
    if (cloth->split->row[l] < 0) {
      for (PetscInt c = 0; c < 3; c++) {
        val[9 * cloth->system->blk_ptr[r] + 4 * c] = cloth->mass[l];
        b[3 * r + c] = dv[3 * r + c] = 0;
      }
      continue;
    }
    for (PetscInt c = 0; c < 3; c++) {
      val[9 * cloth->system->blk_ptr[r] + 4 * c] = cloth->mass[l];
      b[3 * r + c]                               = h * f[3 * l + c];
    }
    /* an effect's own blocks go in with the particle's springs: implicit rows only */
    if (effects && cloth->split->implicit_particle[l]) {
      for (PetscInt i = 0; i < 9; i++) val[9 * cloth->system->blk_ptr[r] + i] -= h * h * EJx[9 * l + i] + h * EJv[9 * l + i];
      for (PetscInt i = 0; i < 3; i++)
        for (PetscInt j = 0; j < 3; j++) b[3 * r + i] += (wx * h * h * EJx[9 * l + 3 * i + j] + wv * h * EJv[9 * l + 3 * i + j]) * w[3 * l + j];
    }
  }
  PetscCall(VecRestoreArray(cloth->system->dv, &dv));
  if (effects) PetscCall(PetscFree2(EJx, EJv));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], bb = cloth->springs.ends[2 * s + 1];
    PetscReal      fa[3], Jx[9], Jv[9], off[9], dw[3];

    if (!cloth->split->implicit[s]) continue;
    ClothSpringEval(&x[3 * a], &x[3 * bb], &v[3 * a], &v[3 * bb], cloth->springs.rest[s], cloth->springs.family[s], ClothSpringMaterialOf(cloth, s), fa, Jx,
                    Jv);
    if (cloth->springs.family[s] == CLOTH_STRUCTURAL && !newton && cloth->mat.compression_ahead)
      ClothSpringCompressionAhead(&x[3 * a], &x[3 * bb], &v[3 * a], &v[3 * bb], cloth->springs.rest[s], h, ClothSpringMaterialOf(cloth, s), Jx);
    for (PetscInt i = 0; i < 9; i++) off[i] = h * h * Jx[i] + h * Jv[i];
    for (PetscInt c = 0; c < 3; c++) dw[c] = w[3 * a + c] - w[3 * bb + c];
    /* the same blocks serve both ends: df_b/dx_b = df_a/dx_a, df_b/dx_a = -df_a/dx_a */
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt  p = e ? bb : a, diag = cloth->system->slot[4 * s + 2 * e], offd = cloth->system->slot[4 * s + 2 * e + 1];
      const PetscReal sign = e ? -1 : 1;

      if (diag < 0) continue;
      for (PetscInt i = 0; i < 9; i++) val[9 * diag + i] -= off[i];
      if (offd >= 0)
        for (PetscInt i = 0; i < 9; i++) val[9 * offd + i] += off[i];
      for (PetscInt i = 0; i < 3; i++)
        for (PetscInt j = 0; j < 3; j++) b[3 * (cloth->split->row[p] - rstart) + i] += sign * (wx * h * h * Jx[3 * i + j] + wv * h * Jv[3 * i + j]) * dw[j];
    }
  }
  if (cloth->contact->n) PetscCall(ClothContactFilter(cloth, cloth->system->blk_ptr, cloth->system->slot, val, b, rstart));
  PetscCall(VecRestoreArray(cloth->system->b, &b));
  PetscCall(VecRestoreArrayRead(Wl, &w));
  PetscCall(VecRestoreArrayRead(Vl, &v));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(W, &Wl));
  PetscCall(VecGhostRestoreLocalForm(V, &Vl));
  PetscCall(VecGhostRestoreLocalForm(X, &Xl));
  PetscCall(ClothAIJFill(cloth, &filled));
  if (!filled) {
    for (PetscInt k = 0; k < n; k++) {
      const PetscInt r = rstart + k, len = cloth->system->blk_ptr[k + 1] - cloth->system->blk_ptr[k];

      PetscCall(MatSetValuesBlocked(cloth->system->A, 1, &r, len, &cloth->system->blk_col[cloth->system->blk_ptr[k]], &val[9 * cloth->system->blk_ptr[k]],
                                    INSERT_VALUES));
    }
    PetscCall(MatAssemblyBegin(cloth->system->A, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(cloth->system->A, MAT_FINAL_ASSEMBLY));
  }
  PetscCall(PetscLogEventEnd(CLOTH_Assembly, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}
