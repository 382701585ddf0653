/* -hc_subregion_solve local: the paper's independent subregions, mapped to ranks. A subregion whose
   particles all live on one rank is solved there by a sequential KSP, with no communication (its
   rows couple only to rows of the same rank, so they form a block of the rank's diagonal block);
   the subregions that cross ranks are solved together by one parallel KSP over their rows. Both
   KSPs take the integrator's defaults and the same PETSc flags as the global one. Explicit rows of
   -hc_system_all_rows count as local. The submatrices are refilled in place while the implicit
   springs stay the same. */
#include "clothimpl.h"

PetscErrorCode ClothSubregionSolve(Cloth cloth)
{
  MPI_Comm           comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt     nl = cloth->nlocal;
  PetscInt           rstart, ncross = 0, nloc = 0, *cross, *loc, its[2] = {0, 0}, itsmax[2], reasons[2] = {PETSC_MAX_INT, PETSC_MAX_INT}, reasonmin[2], ncross_total;
  IS                 iscross, isloc;
  Mat                Ad;
  PetscScalar       *xa;
  const PetscScalar *ba;
  KSPConvergedReason reason;
  PetscBool          reuse;

  PetscFunctionBegin;
  PetscCall(VecGetOwnershipRange(cloth->b, &rstart, NULL));
  rstart /= 3;
  PetscCall(PetscMalloc2(cloth->nrows_local, &cross, cloth->nrows_local, &loc));
  for (PetscInt l = 0; l < nl; l++) {
    if (cloth->row[l] < 0) continue;
    if (cloth->crossing[l]) cross[ncross++] = cloth->row[l];
    else loc[nloc++] = cloth->row[l] - rstart;
  }
  if (!cloth->ksp_local) {
    PetscCall(KSPCreate(PETSC_COMM_SELF, &cloth->ksp_local));
    PetscCall(ClothSystemConfigureKSP(cloth, cloth->ksp_local));
    PetscCall(KSPCreate(comm, &cloth->ksp_cross));
    PetscCall(ClothSystemConfigureKSP(cloth, cloth->ksp_cross));
  }

  /* the same implicit springs give the same subregions: refill the submatrices in place */
  reuse = (PetscBool)!cloth->pattern_changed;
  if (!reuse) {
    PetscCall(MatDestroy(&cloth->A_local));
    PetscCall(MatDestroy(&cloth->A_cross));
    PetscCall(VecDestroy(&cloth->b_local));
    PetscCall(VecDestroy(&cloth->x_local));
  }

  /* the subregions inside this rank */
  if (nloc) {
    PetscCall(MatGetDiagonalBlock(cloth->A, &Ad));
    PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, nloc, loc, PETSC_USE_POINTER, &isloc));
    PetscCall(MatCreateSubMatrix(Ad, isloc, isloc, cloth->A_local ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX, &cloth->A_local));
    PetscCall(ISDestroy(&isloc));
    if (!cloth->b_local) PetscCall(MatCreateVecs(cloth->A_local, &cloth->x_local, &cloth->b_local));
    PetscCall(VecGetArrayRead(cloth->b, &ba));
    PetscCall(VecGetArray(cloth->dv, &xa));
    for (PetscInt k = 0; k < nloc; k++)
      for (PetscInt c = 0; c < 3; c++) {
        PetscCall(VecSetValue(cloth->b_local, 3 * k + c, ba[3 * loc[k] + c], INSERT_VALUES));
        PetscCall(VecSetValue(cloth->x_local, 3 * k + c, xa[3 * loc[k] + c], INSERT_VALUES));
      }
    PetscCall(VecRestoreArray(cloth->dv, &xa));
    PetscCall(VecRestoreArrayRead(cloth->b, &ba));
    PetscCall(VecAssemblyBegin(cloth->b_local));
    PetscCall(VecAssemblyEnd(cloth->b_local));
    PetscCall(VecAssemblyBegin(cloth->x_local));
    PetscCall(VecAssemblyEnd(cloth->x_local));
    if (!reuse) {
      PetscCall(KSPReset(cloth->ksp_local));
      PetscCall(KSPSetOperators(cloth->ksp_local, cloth->A_local, cloth->A_local));
    }
    PetscCall(KSPSolve(cloth->ksp_local, cloth->b_local, cloth->x_local));
    PetscCall(KSPGetIterationNumber(cloth->ksp_local, &its[0]));
    PetscCall(KSPGetConvergedReason(cloth->ksp_local, &reason));
    reasons[0] = reason;
    {
      const PetscScalar *x;

      PetscCall(VecGetArrayRead(cloth->x_local, &x));
      PetscCall(VecGetArray(cloth->dv, &xa));
      for (PetscInt k = 0; k < nloc; k++)
        for (PetscInt c = 0; c < 3; c++) xa[3 * loc[k] + c] = x[3 * k + c];
      PetscCall(VecRestoreArray(cloth->dv, &xa));
      PetscCall(VecRestoreArrayRead(cloth->x_local, &x));
    }
  }

  /* the subregions that cross ranks, together */
  PetscCallMPI(MPIU_Allreduce(&ncross, &ncross_total, 1, MPIU_INT, MPI_SUM, comm));
  if (ncross_total) {
    Vec bc, xc;

    PetscCall(ISCreateBlock(comm, 3, ncross, cross, PETSC_USE_POINTER, &iscross));
    PetscCall(MatCreateSubMatrix(cloth->A, iscross, iscross, cloth->A_cross ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX, &cloth->A_cross));
    PetscCall(VecGetSubVector(cloth->b, iscross, &bc));
    PetscCall(VecGetSubVector(cloth->dv, iscross, &xc));
    if (!reuse) {
      PetscCall(KSPReset(cloth->ksp_cross));
      PetscCall(KSPSetOperators(cloth->ksp_cross, cloth->A_cross, cloth->A_cross));
    }
    PetscCall(KSPSolve(cloth->ksp_cross, bc, xc));
    PetscCall(KSPGetIterationNumber(cloth->ksp_cross, &its[1]));
    PetscCall(KSPGetConvergedReason(cloth->ksp_cross, &reason));
    reasons[1] = reason;
    PetscCall(VecRestoreSubVector(cloth->dv, iscross, &xc));
    PetscCall(VecRestoreSubVector(cloth->b, iscross, &bc));
    PetscCall(ISDestroy(&iscross));
  }
  PetscCall(PetscFree2(cross, loc));

  /* report the larger iteration count, and a failure of either */
  PetscCallMPI(MPIU_Allreduce(its, itsmax, 2, MPIU_INT, MPI_MAX, comm));
  PetscCallMPI(MPIU_Allreduce(reasons, reasonmin, 2, MPIU_INT, MPI_MIN, comm));
  cloth->stats.ksp_iterations = PetscMax(itsmax[0], itsmax[1]);
  reason                      = (KSPConvergedReason)PetscMin(reasonmin[0], reasonmin[1]);
  cloth->stats.ksp_reason     = reason == PETSC_MAX_INT ? KSP_CONVERGED_ITS : reason;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSubregionSolveDestroy(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(KSPDestroy(&cloth->ksp_local));
  PetscCall(KSPDestroy(&cloth->ksp_cross));
  PetscCall(MatDestroy(&cloth->A_local));
  PetscCall(MatDestroy(&cloth->A_cross));
  PetscCall(VecDestroy(&cloth->b_local));
  PetscCall(VecDestroy(&cloth->x_local));
  PetscFunctionReturn(0);
}
