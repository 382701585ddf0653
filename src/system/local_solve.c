/* -hc_subregion_solve local: the paper's independent subregions, mapped to ranks. A subregion whose
   particles all live on one rank is solved there by a sequential KSP, with no communication (its
   rows couple only to rows of the same rank, so they form a block of the rank's diagonal block);
   the subregions that cross ranks are solved together by one parallel KSP over their rows. Both
   KSPs take the integrator's defaults and the same PETSc flags as the global one. Explicit rows of
   -hc_system_all_rows count as local. The submatrices are refilled in place while the implicit
   springs stay the same. */
#include "system.h"
#include "split/split.h"

PetscErrorCode ClothSystemSolveLocal(Cloth cloth, ClothSolveReport *report)
{
  MPI_Comm       comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt nl   = cloth->nlocal;
  PetscInt     rstart, ncross = 0, nloc = 0, *cross, *loc, its[2] = {0, 0}, itsmax[2], reasons[2] = {PETSC_MAX_INT, PETSC_MAX_INT}, reasonmin[2], ncross_total;
  IS           iscross, isloc;
  Mat          Ad;
  PetscScalar *xa;
  const PetscScalar *ba;
  KSPConvergedReason reason;
  PetscBool          reuse;

  PetscFunctionBegin;
  PetscCall(VecGetOwnershipRange(cloth->system->b, &rstart, NULL));
  rstart /= 3;
  PetscCall(PetscMalloc2(cloth->split->nrows_local, &cross, cloth->split->nrows_local, &loc));
  for (PetscInt l = 0; l < nl; l++) {
    if (cloth->split->row[l] < 0) continue;
    if (cloth->split->crossing[l]) cross[ncross++] = cloth->split->row[l];
    else loc[nloc++] = cloth->split->row[l] - rstart;
  }
  if (!cloth->system->ksp_local) {
    PetscCall(KSPCreate(PETSC_COMM_SELF, &cloth->system->ksp_local));
    PetscCall(ClothSystemConfigureKSP(cloth, cloth->system->ksp_local));
    PetscCall(KSPCreate(comm, &cloth->system->ksp_cross));
    PetscCall(ClothSystemConfigureKSP(cloth, cloth->system->ksp_cross));
  }

  /* the same implicit springs give the same subregions: refill the submatrices in place */
  reuse = (PetscBool)!cloth->split->pattern_changed;
  if (!reuse) {
    PetscCall(MatDestroy(&cloth->system->A_local));
    PetscCall(MatDestroy(&cloth->system->A_cross));
    PetscCall(VecDestroy(&cloth->system->b_local));
    PetscCall(VecDestroy(&cloth->system->x_local));
  }

  /* the subregions inside this rank */
  if (nloc) {
    PetscCall(MatGetDiagonalBlock(cloth->system->A, &Ad));
    PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, nloc, loc, PETSC_USE_POINTER, &isloc));
    PetscCall(MatCreateSubMatrix(Ad, isloc, isloc, cloth->system->A_local ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX, &cloth->system->A_local));
    PetscCall(ISDestroy(&isloc));
    if (!cloth->system->b_local) PetscCall(MatCreateVecs(cloth->system->A_local, &cloth->system->x_local, &cloth->system->b_local));
    PetscCall(VecGetArrayRead(cloth->system->b, &ba));
    PetscCall(VecGetArray(cloth->system->dv, &xa));
    for (PetscInt k = 0; k < nloc; k++)
      for (PetscInt c = 0; c < 3; c++) {
        PetscCall(VecSetValue(cloth->system->b_local, 3 * k + c, ba[3 * loc[k] + c], INSERT_VALUES));
        PetscCall(VecSetValue(cloth->system->x_local, 3 * k + c, xa[3 * loc[k] + c], INSERT_VALUES));
      }
    PetscCall(VecRestoreArray(cloth->system->dv, &xa));
    PetscCall(VecRestoreArrayRead(cloth->system->b, &ba));
    PetscCall(VecAssemblyBegin(cloth->system->b_local));
    PetscCall(VecAssemblyEnd(cloth->system->b_local));
    PetscCall(VecAssemblyBegin(cloth->system->x_local));
    PetscCall(VecAssemblyEnd(cloth->system->x_local));
    if (!reuse) {
      PetscCall(KSPReset(cloth->system->ksp_local));
      PetscCall(KSPSetOperators(cloth->system->ksp_local, cloth->system->A_local, cloth->system->A_local));
    }
    PetscCall(KSPSolve(cloth->system->ksp_local, cloth->system->b_local, cloth->system->x_local));
    PetscCall(KSPGetIterationNumber(cloth->system->ksp_local, &its[0]));
    PetscCall(KSPGetConvergedReason(cloth->system->ksp_local, &reason));
    reasons[0] = reason;
    {
      const PetscScalar *x;

      PetscCall(VecGetArrayRead(cloth->system->x_local, &x));
      PetscCall(VecGetArray(cloth->system->dv, &xa));
      for (PetscInt k = 0; k < nloc; k++)
        for (PetscInt c = 0; c < 3; c++) xa[3 * loc[k] + c] = x[3 * k + c];
      PetscCall(VecRestoreArray(cloth->system->dv, &xa));
      PetscCall(VecRestoreArrayRead(cloth->system->x_local, &x));
    }
  }

  /* the subregions that cross ranks, together */
  PetscCallMPI(MPIU_Allreduce(&ncross, &ncross_total, 1, MPIU_INT, MPI_SUM, comm));
  if (ncross_total) {
    Vec bc, xc;

    PetscCall(ISCreateBlock(comm, 3, ncross, cross, PETSC_USE_POINTER, &iscross));
    PetscCall(MatCreateSubMatrix(cloth->system->A, iscross, iscross, cloth->system->A_cross ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX, &cloth->system->A_cross));
    PetscCall(VecGetSubVector(cloth->system->b, iscross, &bc));
    PetscCall(VecGetSubVector(cloth->system->dv, iscross, &xc));
    if (!reuse) {
      PetscCall(KSPReset(cloth->system->ksp_cross));
      PetscCall(KSPSetOperators(cloth->system->ksp_cross, cloth->system->A_cross, cloth->system->A_cross));
    }
    PetscCall(KSPSolve(cloth->system->ksp_cross, bc, xc));
    PetscCall(KSPGetIterationNumber(cloth->system->ksp_cross, &its[1]));
    PetscCall(KSPGetConvergedReason(cloth->system->ksp_cross, &reason));
    reasons[1] = reason;
    PetscCall(VecRestoreSubVector(cloth->system->dv, iscross, &xc));
    PetscCall(VecRestoreSubVector(cloth->system->b, iscross, &bc));
    PetscCall(ISDestroy(&iscross));
  }
  PetscCall(PetscFree2(cross, loc));

  /* report the larger iteration count, and a failure of either */
  PetscCallMPI(MPIU_Allreduce(its, itsmax, 2, MPIU_INT, MPI_MAX, comm));
  PetscCallMPI(MPIU_Allreduce(reasons, reasonmin, 2, MPIU_INT, MPI_MIN, comm));
  report->iterations = PetscMax(itsmax[0], itsmax[1]);
  reason             = (KSPConvergedReason)PetscMin(reasonmin[0], reasonmin[1]);
  report->reason     = reason == PETSC_MAX_INT ? KSP_CONVERGED_ITS : reason;
  PetscFunctionReturn(0);
}
