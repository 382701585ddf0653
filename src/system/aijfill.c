/* Refilling an AIJ matrix without MatSetValues. Inserting 3x3 blocks through MatSetValuesBlocked
   searches every one of the 9 values' columns on every step. An AIJ matrix of a new pattern is
   instead made from the block rows' own arrays, each value's place known as they are laid out,
   and every step writes the values there directly (about 5x faster assembly on a 1000x1000
   cloth). Other matrix types keep MatSetValuesBlocked. */
#include "system.h"
#include "split/split.h"

/* the diagonal and off-diagonal (NULL on one rank) parts of an AIJ matrix */
static PetscErrorCode Parts(Mat A, Mat *Ad, Mat *Ao)
{
  PetscBool mpi;

  PetscFunctionBegin;
  PetscCall(PetscObjectTypeCompare((PetscObject)A, MATMPIAIJ, &mpi));
  *Ad = A;
  *Ao = NULL;
  if (mpi) PetscCall(MatMPIAIJGetSeqAIJ(A, Ad, Ao, NULL));
  PetscFunctionReturn(0);
}

static PetscErrorCode FreeArrays(void *ctx)
{
  void **arrays = (void **)ctx;

  PetscFunctionBegin;
  for (PetscInt i = 0; i < 6; i++) PetscCall(PetscFree(arrays[i]));
  PetscCall(PetscFree(arrays));
  PetscFunctionReturn(0);
}

/* The AIJ matrix of the pattern's block rows (blk_ptr, blk_col), made from its own arrays: scalar
   row 3k+i holds, for each block of block row k in the order of its column, that block's row i.
   On more than one rank the blocks whose column another rank owns go to the off-diagonal part
   (global columns, which the assembly compacts in place, keeping each value's place). The values
   start at zero, and aij_pos says where each block value goes. The arrays live as long as the
   matrix (composed with it). Replaces cloth->system->A, whose type and options it keeps. */
PetscErrorCode ClothAIJCreate(Cloth cloth)
{
  const PetscInt n = cloth->split->npattern_local, *ptr = cloth->system->blk_ptr, *col = cloth->system->blk_col;
  const PetscInt nblk = ptr[n];
  PetscInt      *ia, *ja, *oi, *oj, *rank, rstart, nd = 0, no = 0;
  void         **arrays;
  PetscScalar   *a, *oa;
  PetscContainer keep;
  const char    *prefix;
  PetscMPIInt    size;
  Mat            A;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)cloth->system->A), &size));
  /* the matrix to replace has no layout yet: the block rows' start is the sum of the ranks' before */
  PetscCallMPI(MPI_Scan(&n, &rstart, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth->system->A)));
  rstart -= n;
  for (PetscInt b = 0; b < nblk; b++) {
    if (col[b] >= rstart && col[b] < rstart + n) nd++;
    else no++;
  }
  PetscCall(PetscMalloc1(3 * n + 1, &ia));
  PetscCall(PetscMalloc1(9 * nd, &ja));
  PetscCall(PetscCalloc1(9 * nd, &a));
  PetscCall(PetscMalloc1(3 * n + 1, &oi));
  PetscCall(PetscMalloc1(9 * no, &oj));
  PetscCall(PetscCalloc1(9 * no, &oa));
  PetscCall(PetscMalloc1(nblk, &rank));
  PetscCall(PetscFree(cloth->system->aij_pos));
  PetscCall(PetscMalloc1(9 * nblk, &cloth->system->aij_pos));
  for (PetscInt k = 0, dstart = 0, ostart = 0; k < n; k++) {
    PetscInt dlen = 0, olen = 0;

    /* each block's place among its row's blocks of the same part, by column (a row has a dozen or so) */
    for (PetscInt b = ptr[k]; b < ptr[k + 1]; b++) {
      const PetscBool diag = (PetscBool)(col[b] >= rstart && col[b] < rstart + n);

      rank[b] = 0;
      for (PetscInt c = ptr[k]; c < ptr[k + 1]; c++) rank[b] += (col[c] >= rstart && col[c] < rstart + n) == diag && col[c] < col[b];
      if (diag) dlen++;
      else olen++;
    }
    for (PetscInt i = 0; i < 3; i++) {
      const PetscInt drow = dstart + 3 * dlen * i, orow = ostart + 3 * olen * i;

      ia[3 * k + i] = drow;
      oi[3 * k + i] = orow;
      for (PetscInt b = ptr[k]; b < ptr[k + 1]; b++)
        for (PetscInt j = 0; j < 3; j++) {
          /* blk_val holds each block column-major; aij_pos < 0 names the off-diagonal part */
          if (col[b] >= rstart && col[b] < rstart + n) {
            ja[drow + 3 * rank[b] + j]                = 3 * (col[b] - rstart) + j;
            cloth->system->aij_pos[9 * b + 3 * j + i] = drow + 3 * rank[b] + j;
          } else {
            oj[orow + 3 * rank[b] + j]                = 3 * col[b] + j;
            cloth->system->aij_pos[9 * b + 3 * j + i] = -(orow + 3 * rank[b] + j + 1);
          }
        }
    }
    dstart += 9 * dlen;
    ostart += 9 * olen;
  }
  ia[3 * n] = 9 * nd;
  oi[3 * n] = 9 * no;
  PetscCall(PetscFree(rank));
  PetscCall(MatGetOptionsPrefix(cloth->system->A, &prefix));
  if (size == 1) {
    PetscCall(MatCreateSeqAIJWithArrays(PETSC_COMM_SELF, 3 * n, 3 * n, ia, ja, a, &A));
  } else {
    PetscCall(MatCreateMPIAIJWithSplitArrays(PetscObjectComm((PetscObject)cloth->system->A), 3 * n, 3 * n, PETSC_DETERMINE, PETSC_DETERMINE, ia, ja, a, oi, oj,
                                             oa, &A));
  }
  PetscCall(MatSetOptionsPrefix(A, prefix));
  PetscCall(MatSetBlockSize(A, 3));
  PetscCall(PetscMalloc1(6, &arrays));
  arrays[0] = ia;
  arrays[1] = ja;
  arrays[2] = a;
  arrays[3] = oi;
  arrays[4] = oj;
  arrays[5] = oa;
  PetscCall(PetscContainerCreate(PETSC_COMM_SELF, &keep));
  PetscCall(PetscContainerSetPointer(keep, arrays));
  PetscCall(PetscContainerSetUserDestroy(keep, FreeArrays));
  PetscCall(PetscObjectCompose((PetscObject)A, "hycloth_pattern_arrays", (PetscObject)keep));
  PetscCall(PetscContainerDestroy(&keep));
  PetscCall(MatDestroy(&cloth->system->A));
  cloth->system->A          = A;
  cloth->system->aij_mapped = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* Write this step's block values straight into the AIJ arrays; *done is false for other types */
PetscErrorCode ClothAIJFill(Cloth cloth, PetscBool *done)
{
  Mat          Ad, Ao;
  PetscScalar *ad, *ao = NULL;
  PetscInt     nd, no = 0, nval = 9 * cloth->system->blk_ptr[cloth->split->npattern_local];

  PetscFunctionBegin;
  *done = PETSC_FALSE;
  if (!cloth->system->aij_mapped) PetscFunctionReturn(0);
  PetscCall(Parts(cloth->system->A, &Ad, &Ao));
  {
    MatInfo info;

    PetscCall(MatGetInfo(Ad, MAT_LOCAL, &info));
    nd = (PetscInt)info.nz_used;
    if (Ao) {
      PetscCall(MatGetInfo(Ao, MAT_LOCAL, &info));
      no = (PetscInt)info.nz_used;
    }
  }
  PetscCall(MatSeqAIJGetArrayWrite(Ad, &ad));
  PetscCall(PetscArrayzero(ad, nd));
  if (Ao) {
    PetscCall(MatSeqAIJGetArrayWrite(Ao, &ao));
    PetscCall(PetscArrayzero(ao, no));
  }
  for (PetscInt v = 0; v < nval; v++) {
    const PetscInt p = cloth->system->aij_pos[v];

    if (p >= 0) ad[p] += cloth->system->blk_val[v];
    else ao[-p - 1] += cloth->system->blk_val[v];
  }
  if (Ao) PetscCall(MatSeqAIJRestoreArrayWrite(Ao, &ao));
  PetscCall(MatSeqAIJRestoreArrayWrite(Ad, &ad));
  /* the parts' states moved; tell the parallel matrix its values changed too */
  PetscCall(PetscObjectStateIncrease((PetscObject)cloth->system->A));
  *done = PETSC_TRUE;
  PetscFunctionReturn(0);
}
