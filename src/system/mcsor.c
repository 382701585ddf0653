/* PCHCMCSOR ("hcmcsor", -pc_type hcmcsor): SOR that stays Gauss-Seidel across ranks. PETSc's
   parallel SOR is block Jacobi between ranks (each rank sweeps its own rows with its neighbours'
   values of the previous iteration), so the paper's method gets weaker with every rank. Here the
   block rows (3x3 blocks, bs = 3) are coloured with MatColoring on the matrix's block graph, so
   that no two rows of one colour are joined; a sweep updates the rows colour by colour (block
   Gauss-Seidel with the 3x3 diagonal block inverted, relaxed by -pc_hcmcsor_omega) and sends the
   new values of that colour to the ranks that hold them as ghosts before the next colour. A sweep
   is then Gauss-Seidel in the colour ordering on any number of ranks: the iteration does not
   change with the rank count except through the colouring itself.

   Forward sweeps serve Richardson (the paper's method; both PETSc paths: PCApply, one sweep from
   zero per iteration when the residual is computed, and PCApplyRichardson, the fixed sweeps of
   -ksp_norm_type none); -pc_hcmcsor_symmetric sweeps forward then backward, a symmetric
   preconditioner for CG. Colours are computed once per matrix pattern (the Mat's id and its
   nonzero state); values are re-read at every PCSetUp. AIJ and BAIJ, sequential and MPI. */
#include "system.h"
#include "split/split.h"
#include <petsc/private/pcimpl.h>

static PetscLogEvent HCMCSOR_Color, HCMCSOR_Sweep;

typedef struct {
  /* options */
  PetscReal        omega;
  PetscInt         its;
  PetscBool        symmetric;
  PetscInt         coloring; /* index into Colorings */
  /* the pattern these arrays describe */
  PetscBool        ready;
  PetscObjectId    matid;
  PetscObjectState nzstate;
  PetscBool        baij;
  PetscInt         nb, ng; /* local block rows; ghost blocks */
  PetscInt         ncolors;
  PetscInt        *cptr, *crow;      /* rows of colour c: crow[cptr[c] .. cptr[c+1]) */
  PetscInt        *bptr, *bcol;      /* off-diagonal blocks of row i: bptr[i] .. bptr[i+1]; a column below nb is local, nb + g is ghost g */
  PetscInt        *nlow;             /* the first nlow[i] of them have a lower colour than row i */
  PetscInt        *dpos, *opos;      /* where each value of the diagonal (off-diagonal) part goes in val */
  PetscInt         nd, no;           /* their lengths */
  PetscInt         minrows, maxrows; /* rows per colour, over all ranks, for the viewer */
  PetscScalar     *val;              /* 9 per local diagonal block (row-major), then 9 per off-diagonal block */
  PetscScalar     *idiag;            /* 9 per row: the inverse of its diagonal block */
  Vec              lvec;             /* the ghost blocks' values */
  VecScatter       all, *color;      /* every ghost; the ghosts of one colour */
} PC_HCMCSOR;

static const char *const Colorings[] = {"keyed", MATCOLORINGGREEDY, MATCOLORINGJP};

static PetscErrorCode PatternDestroy(PC_HCMCSOR *mc)
{
  PetscFunctionBegin;
  if (mc->color)
    for (PetscInt c = 0; c < mc->ncolors; c++) PetscCall(VecScatterDestroy(&mc->color[c]));
  PetscCall(PetscFree(mc->color));
  PetscCall(VecScatterDestroy(&mc->all));
  PetscCall(VecDestroy(&mc->lvec));
  PetscCall(PetscFree(mc->cptr));
  PetscCall(PetscFree3(mc->crow, mc->bptr, mc->nlow));
  PetscCall(PetscFree(mc->bcol));
  PetscCall(PetscFree(mc->dpos));
  PetscCall(PetscFree(mc->opos));
  PetscCall(PetscFree2(mc->val, mc->idiag));
  mc->ready   = PETSC_FALSE;
  mc->ncolors = 0;
  PetscFunctionReturn(0);
}

/* The local diagonal and off-diagonal parts of the matrix (Ao NULL on one rank) and, for Ao, the
   global column of each of its columns (scalar columns for AIJ, block columns for BAIJ) */
static PetscErrorCode GetParts(Mat P, PetscBool baij, Mat *Ad, Mat *Ao, const PetscInt **garray)
{
  PetscMPIInt size;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)P), &size));
  *Ao     = NULL;
  *garray = NULL;
  if (size == 1) {
    PetscBool mpi;

    /* a one-rank MPI matrix still has its two parts */
    PetscCall(PetscObjectTypeCompareAny((PetscObject)P, &mpi, MATMPIAIJ, MATMPIBAIJ, ""));
    if (!mpi) {
      *Ad = P;
      PetscFunctionReturn(0);
    }
  }
  if (baij) PetscCall(MatMPIBAIJGetSeqBAIJ(P, Ad, Ao, garray));
  else PetscCall(MatMPIAIJGetSeqAIJ(P, Ad, Ao, garray));
  PetscFunctionReturn(0);
}

/* The block pattern of one part: for each local block row, its block columns (local numbering of
   the part), unsorted and possibly repeated for AIJ; *cnt[i] of them in blk[ptr[i] ...] */
static PetscErrorCode PartBlockRows(Mat part, PetscBool baij, PetscInt nb, const PetscInt *colmap, PetscInt **ptr, PetscInt **blk)
{
  const PetscInt *ia, *ja;
  PetscInt        n;
  PetscBool       done;

  PetscFunctionBegin;
  PetscCall(PetscCalloc1(nb + 1, ptr));
  PetscCall(MatGetRowIJ(part, 0, PETSC_FALSE, baij, &n, &ia, &ja, &done));
  PetscCheck(done, PETSC_COMM_SELF, PETSC_ERR_SUP, "PC hcmcsor: cannot read the matrix's rows");
  PetscCheck(n == (baij ? nb : 3 * nb), PETSC_COMM_SELF, PETSC_ERR_PLIB, "PC hcmcsor: %" PetscInt_FMT " rows in a part of %" PetscInt_FMT " block rows", n, nb);
  for (PetscInt r = 0; r < n; r++) (*ptr)[(baij ? r : r / 3) + 1] += ia[r + 1] - ia[r];
  for (PetscInt i = 0; i < nb; i++) (*ptr)[i + 1] += (*ptr)[i];
  PetscCall(PetscMalloc1((*ptr)[nb] + 1, blk));
  for (PetscInt r = 0, at = 0; r < n; r++)
    for (PetscInt k = ia[r]; k < ia[r + 1]; k++) (*blk)[at++] = colmap ? colmap[ja[k]] : (baij ? ja[k] : ja[k] / 3);
  PetscCall(MatRestoreRowIJ(part, 0, PETSC_FALSE, baij, &n, &ia, &ja, &done));
  PetscFunctionReturn(0);
}

/* Where each stored value of a part goes in val: row-major 3x3 blocks, the diagonal block of row i
   at 9 i, off-diagonal block e at 9 (nb + e). colmap (the off-diagonal part's) maps the part's
   columns to the sweep's block columns; garray to global columns, for an AIJ entry's place in its block. */
static PetscErrorCode PartPositions(PC_HCMCSOR *mc, Mat part, const PetscInt *colmap, const PetscInt *garray, PetscInt **pos, PetscInt *npos)
{
  const PetscInt *ia, *ja;
  PetscInt        n;
  PetscBool       done;

  PetscFunctionBegin;
  PetscCall(MatGetRowIJ(part, 0, PETSC_FALSE, mc->baij, &n, &ia, &ja, &done));
  *npos = (mc->baij ? 9 : 1) * ia[n];
  PetscCall(PetscMalloc1(*npos + 1, pos));
  for (PetscInt r = 0; r < n; r++) {
    const PetscInt i = mc->baij ? r : r / 3;

    for (PetscInt k = ia[r]; k < ia[r + 1]; k++) {
      const PetscInt J    = colmap ? colmap[ja[k]] : (mc->baij ? ja[k] : ja[k] / 3);
      PetscInt       base = -1;

      if (!colmap && J == i) base = 9 * i;
      else
        for (PetscInt e = mc->bptr[i]; e < mc->bptr[i + 1] && base < 0; e++)
          if (mc->bcol[e] == J) base = 9 * (mc->nb + e);
      PetscCheck(base >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "PC hcmcsor: block (%" PetscInt_FMT ", %" PetscInt_FMT ") not in the pattern", i, J);
      if (mc->baij) /* BAIJ stores each block column by column */
        for (PetscInt c = 0; c < 3; c++)
          for (PetscInt rr = 0; rr < 3; rr++) (*pos)[9 * k + 3 * c + rr] = base + 3 * rr + c;
      else (*pos)[k] = base + 3 * (r % 3) + (garray ? garray[ja[k]] : ja[k]) % 3;
    }
  }
  PetscCall(MatRestoreRowIJ(part, 0, PETSC_FALSE, mc->baij, &n, &ia, &ja, &done));
  PetscFunctionReturn(0);
}

/* Copy a per-row integer to the ghosts (through a scalar vector: the values are small integers) */
static PetscErrorCode Exchange(Vec rowvec, Vec ghostvec, VecScatter sc, const PetscInt row[], PetscInt ghost[])
{
  PetscScalar *a;
  PetscInt     n;

  PetscFunctionBegin;
  if (!sc) PetscFunctionReturn(0);
  PetscCall(VecGetLocalSize(rowvec, &n));
  PetscCall(VecGetArray(rowvec, &a));
  for (PetscInt i = 0; i < n; i++) a[i] = (PetscScalar)row[i];
  PetscCall(VecRestoreArray(rowvec, &a));
  PetscCall(VecScatterBegin(sc, rowvec, ghostvec, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(sc, rowvec, ghostvec, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecGetLocalSize(ghostvec, &n));
  PetscCall(VecGetArray(ghostvec, &a));
  for (PetscInt g = 0; g < n; g++) ghost[g] = (PetscInt)PetscRealPart(a[g]);
  PetscCall(VecRestoreArray(ghostvec, &a));
  PetscFunctionReturn(0);
}

/* A well-mixed 64-bit hash of a key (splitmix64's finaliser) */
static inline PetscInt64 Mix(PetscInt64 key)
{
  unsigned long long z = (unsigned long long)key + 0x9E3779B97F4A7C15ULL;

  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return (PetscInt64)((z ^ (z >> 31)) >> 12); /* 52 bits: exact in a double */
}

/* -pc_hcmcsor_coloring keyed: greedy colouring in the order of a hash of each row's key (Jones-
   Plassmann: a row takes the smallest colour its coloured neighbours leave once every neighbour of
   higher weight has one). The colours depend on the keys only, not on the ranks, when the keys do
   not: the cloth's matrix carries its particles' input indices ("hcmcsor_keys",
   ClothSystemComposeRowKeys); another matrix's rows are keyed by their global index. */
static PetscErrorCode ColorKeyed(PC_HCMCSOR *mc, Mat P, Vec rowvec, Vec ghostvec, VecScatter sc, PetscInt color[], PetscInt gcolor[])
{
  MPI_Comm     comm;
  Vec          keys = NULL;
  PetscReal   *w, *gw, *sorted;
  PetscInt     rstart, left, used[64], *perm;
  PetscScalar *a;

  PetscFunctionBegin;
  PetscCall(PetscObjectGetComm((PetscObject)P, &comm));
  PetscCall(PetscObjectQuery((PetscObject)P, "hcmcsor_keys", (PetscObject *)&keys));
  PetscCall(MatGetOwnershipRange(P, &rstart, NULL));
  rstart /= 3;
  PetscCall(PetscMalloc2(mc->nb + 1, &w, mc->ng + 1, &gw));
  if (keys) {
    const PetscScalar *k;
    PetscInt           n;

    PetscCall(VecGetLocalSize(keys, &n));
    PetscCheck(n == mc->nb, PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ, "PC hcmcsor: %" PetscInt_FMT " row keys for %" PetscInt_FMT " block rows", n, mc->nb);
    PetscCall(VecGetArrayRead(keys, &k));
    for (PetscInt i = 0; i < mc->nb; i++) w[i] = (PetscReal)PetscRealPart(k[i]);
    PetscCall(VecRestoreArrayRead(keys, &k));
  } else
    for (PetscInt i = 0; i < mc->nb; i++) w[i] = (PetscReal)(rstart + i);
  /* weight: the hash's top 20 bits, then the key itself (below 2^32), so that no two are equal */
  for (PetscInt i = 0; i < mc->nb; i++) w[i] = (PetscReal)(Mix((PetscInt64)w[i]) >> 32) * 4294967296.0 + w[i];
  PetscCall(VecGetArray(rowvec, &a));
  for (PetscInt i = 0; i < mc->nb; i++) a[i] = w[i];
  PetscCall(VecRestoreArray(rowvec, &a));
  if (sc) {
    PetscCall(VecScatterBegin(sc, rowvec, ghostvec, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(sc, rowvec, ghostvec, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecGetArray(ghostvec, &a));
    for (PetscInt g = 0; g < mc->ng; g++) gw[g] = PetscRealPart(a[g]);
    PetscCall(VecRestoreArray(ghostvec, &a));
  }
  for (PetscInt i = 0; i < mc->nb; i++) color[i] = -1;
  for (PetscInt g = 0; g < mc->ng; g++) gcolor[g] = -1;
  PetscCall(PetscMalloc2(mc->nb + 1, &perm, mc->nb + 1, &sorted));
  for (PetscInt i = 0; i < mc->nb; i++) {
    perm[i]   = i;
    sorted[i] = w[i];
  }
  PetscCall(PetscSortRealWithPermutation(mc->nb, sorted, perm));
  for (PetscInt round = 0;; round++) {
    PetscBool progress = PETSC_TRUE;

    while (progress) { /* local passes until no row can go on without its ghosts' news */
      progress = PETSC_FALSE;
      for (PetscInt k = mc->nb - 1; k >= 0; k--) { /* heaviest first: one pass colours all that waits on no ghost */
        const PetscInt i     = perm[k];
        PetscBool      ready = PETSC_TRUE;
        PetscInt       c;

        if (color[i] >= 0) continue;
        for (PetscInt e = mc->bptr[i]; e < mc->bptr[i + 1] && ready; e++) {
          const PetscInt J = mc->bcol[e];

          if (J < mc->nb) ready = (PetscBool)(color[J] >= 0 || w[J] < w[i]);
          else ready = (PetscBool)(gcolor[J - mc->nb] >= 0 || gw[J - mc->nb] < w[i]);
        }
        if (!ready) continue;
        PetscCall(PetscArrayzero(used, 64));
        for (PetscInt e = mc->bptr[i]; e < mc->bptr[i + 1]; e++) {
          const PetscInt J = mc->bcol[e], cj = J < mc->nb ? color[J] : gcolor[J - mc->nb];

          if (cj >= 0) used[cj] = 1;
        }
        for (c = 0; used[c]; c++) { }
        color[i] = c;
        progress = PETSC_TRUE;
      }
    }
    left = 0;
    for (PetscInt i = 0; i < mc->nb; i++) left += color[i] < 0;
    PetscCall(MPIU_Allreduce(MPI_IN_PLACE, &left, 1, MPIU_INT, MPI_SUM, comm));
    if (!left) break;
    PetscCheck(round < 100000, comm, PETSC_ERR_PLIB, "PC hcmcsor: the keyed colouring made no progress");
    PetscCall(Exchange(rowvec, ghostvec, sc, color, gcolor));
  }
  PetscCall(PetscFree2(w, gw));
  PetscCall(PetscFree2(perm, sorted));
  PetscFunctionReturn(0);
}

/* -pc_hcmcsor_coloring greedy or jp: PETSc's MatColoring of the block graph (one scalar row per
   block row), distance 1; its colours depend on the partition */
static PetscErrorCode ColorMatColoring(PC_HCMCSOR *mc, MPI_Comm comm, PetscInt rstart, const PetscInt ghost[], const PetscInt dnnz[], const PetscInt onnz[],
                                       PetscInt color[])
{
  Mat                    G;
  MatColoring            coloring;
  ISColoring             iscoloring;
  const ISColoringValue *colors;
  PetscInt               n, nc;

  PetscFunctionBegin;
  PetscCall(MatCreateAIJ(comm, mc->nb, mc->nb, PETSC_DETERMINE, PETSC_DETERMINE, 0, dnnz, 0, onnz, &G));
  PetscCall(MatSetOption(G, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
  for (PetscInt i = 0; i < mc->nb; i++) {
    PetscInt    row = rstart + i, cols[64];
    PetscScalar ones[64];

    n         = 0;
    cols[n]   = row;
    ones[n++] = 1;
    for (PetscInt e = mc->bptr[i]; e < mc->bptr[i + 1]; e++) {
      const PetscInt J = mc->bcol[e];

      cols[n]   = J < mc->nb ? rstart + J : ghost[J - mc->nb];
      ones[n++] = 1;
    }
    PetscCall(MatSetValues(G, 1, &row, n, cols, ones, INSERT_VALUES));
  }
  PetscCall(MatAssemblyBegin(G, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(G, MAT_FINAL_ASSEMBLY));
  PetscCall(MatColoringCreate(G, &coloring));
  PetscCall(MatColoringSetType(coloring, Colorings[mc->coloring]));
  PetscCall(MatColoringSetDistance(coloring, 1));
  PetscCall(MatColoringApply(coloring, &iscoloring));
  PetscCall(ISColoringGetColors(iscoloring, &n, &nc, &colors));
  PetscCheck(n == mc->nb, PETSC_COMM_SELF, PETSC_ERR_PLIB, "PC hcmcsor: %" PetscInt_FMT " colours for %" PetscInt_FMT " rows", n, mc->nb);
  for (PetscInt i = 0; i < mc->nb; i++) color[i] = colors[i];
  PetscCall(ISColoringDestroy(&iscoloring));
  PetscCall(MatColoringDestroy(&coloring));
  PetscCall(MatDestroy(&G));
  PetscFunctionReturn(0);
}

/* The block graph, its colouring, the rows of each colour in their sweep layout, the value maps,
   and the scatters of the ghosts: once per pattern */
static PetscErrorCode PatternCreate(PC pc)
{
  PC_HCMCSOR     *mc = (PC_HCMCSOR *)pc->data;
  Mat             P  = pc->pmat, Ad, Ao;
  MPI_Comm        comm;
  PetscMPIInt     size;
  const PetscInt *garray;
  PetscInt       *dptr, *dblk, *optr = NULL, *oblk = NULL, *ocol = NULL, *ghost = NULL, *gcolor, *color, rstart, ngarray = 0;
  PetscInt       *dnnz, *onnz, *mark, *cnt;
  Vec             rowvec, ghostvec;
  VecScatter      rowscatter = NULL;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(HCMCSOR_Color, pc, 0, 0, 0));
  PetscCall(PetscObjectGetComm((PetscObject)pc, &comm));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(MatGetOwnershipRange(P, &rstart, NULL));
  rstart /= 3;
  PetscCall(MatGetLocalSize(P, &mc->nb, NULL));
  mc->nb /= 3;
  PetscCall(GetParts(P, mc->baij, &Ad, &Ao, &garray));

  /* ghost blocks: the distinct block columns of the off-diagonal part, ascending (garray is) */
  mc->ng = 0;
  if (Ao) {
    PetscCall(MatGetSize(Ao, NULL, &ngarray));
    if (mc->baij) ngarray /= 3;
    PetscCall(PetscMalloc2(ngarray + 1, &ghost, ngarray + 1, &ocol));
    for (PetscInt k = 0; k < ngarray; k++) {
      const PetscInt J = mc->baij ? garray[k] : garray[k] / 3;

      if (!mc->ng || ghost[mc->ng - 1] != J) ghost[mc->ng++] = J;
      ocol[k] = mc->nb + mc->ng - 1; /* Ao's column k is ghost block ng - 1 */
    }
  }
  PetscCall(PartBlockRows(Ad, mc->baij, mc->nb, NULL, &dptr, &dblk));
  if (Ao) PetscCall(PartBlockRows(Ao, mc->baij, mc->nb, ocol, &optr, &oblk));

  /* each row's distinct off-diagonal blocks, local then ghost (unsorted within) */
  PetscCall(PetscMalloc3(mc->nb + 1, &mc->crow, mc->nb + 1, &mc->bptr, mc->nb + 1, &mc->nlow));
  PetscCall(PetscMalloc3(mc->nb + mc->ng + 1, &mark, mc->nb + 1, &dnnz, mc->nb + 1, &onnz));
  for (PetscInt J = 0; J < mc->nb + mc->ng; J++) mark[J] = -1;
  PetscCall(PetscMalloc1(dptr[mc->nb] + (optr ? optr[mc->nb] : 0) + 1, &mc->bcol));
  mc->bptr[0] = 0;
  for (PetscInt i = 0, at = 0; i < mc->nb; i++) {
    dnnz[i] = 1;
    onnz[i] = 0;
    for (PetscInt k = dptr[i]; k < dptr[i + 1]; k++)
      if (dblk[k] != i && mark[dblk[k]] != i) {
        mark[dblk[k]]  = i;
        mc->bcol[at++] = dblk[k];
        dnnz[i]++;
      }
    if (optr)
      for (PetscInt k = optr[i]; k < optr[i + 1]; k++)
        if (mark[oblk[k]] != i) {
          mark[oblk[k]]  = i;
          mc->bcol[at++] = oblk[k];
          onnz[i]++;
        }
    mc->bptr[i + 1] = at;
    PetscCheck(at - mc->bptr[i] < 63, PETSC_COMM_SELF, PETSC_ERR_SUP, "PC hcmcsor: block row %" PetscInt_FMT " has %" PetscInt_FMT " blocks (at most 63)",
               rstart + i, at - mc->bptr[i] + 1);
  }
  PetscCall(PetscFree(dptr));
  PetscCall(PetscFree(dblk));
  PetscCall(PetscFree(optr));
  PetscCall(PetscFree(oblk));

  /* one value per block row, and its copy at the ghosts: for the keyed colouring's rounds and the ghosts' colours */
  PetscCall(VecCreateMPI(comm, mc->nb, PETSC_DETERMINE, &rowvec));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, mc->ng, &ghostvec));
  if (size > 1) {
    IS from;

    PetscCall(ISCreateGeneral(PETSC_COMM_SELF, mc->ng, ghost, PETSC_USE_POINTER, &from));
    PetscCall(VecScatterCreate(rowvec, from, ghostvec, NULL, &rowscatter));
    PetscCall(ISDestroy(&from));
  }
  PetscCall(PetscMalloc2(mc->nb + 1, &color, mc->ng + 1, &gcolor));
  if (mc->coloring == 0) PetscCall(ColorKeyed(mc, P, rowvec, ghostvec, rowscatter, color, gcolor));
  else PetscCall(ColorMatColoring(mc, comm, rstart, ghost, dnnz, onnz, color));
  {
    PetscInt maxc = -1;

    for (PetscInt i = 0; i < mc->nb; i++) maxc = PetscMax(maxc, color[i]);
    PetscCall(MPIU_Allreduce(&maxc, &mc->ncolors, 1, MPIU_INT, MPI_MAX, comm));
    mc->ncolors++;
  }
  PetscCall(Exchange(rowvec, ghostvec, rowscatter, color, gcolor));
  PetscCall(VecScatterDestroy(&rowscatter));
  PetscCall(VecDestroy(&rowvec));
  PetscCall(VecDestroy(&ghostvec));

  /* the scatters of the sweeps: every ghost, and the ghosts of each colour, as 3-vectors */
  if (size > 1) {
    Vec       xtemplate;
    IS        from;
    PetscInt *gfrom, *gto;

    PetscCall(MatCreateVecs(P, &xtemplate, NULL));
    PetscCall(VecCreateSeq(PETSC_COMM_SELF, 3 * mc->ng, &mc->lvec));
    PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, mc->ng, ghost, PETSC_USE_POINTER, &from));
    PetscCall(VecScatterCreate(xtemplate, from, mc->lvec, NULL, &mc->all));
    PetscCall(ISDestroy(&from));
    PetscCall(PetscCalloc1(mc->ncolors, &mc->color));
    PetscCall(PetscMalloc2(mc->ng + 1, &gfrom, mc->ng + 1, &gto));
    for (PetscInt c = 0; c < mc->ncolors; c++) {
      IS       isfrom, isto;
      PetscInt n = 0;

      for (PetscInt g = 0; g < mc->ng; g++)
        if (gcolor[g] == c) {
          gfrom[n] = ghost[g];
          gto[n++] = g;
        }
      PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, n, gfrom, PETSC_COPY_VALUES, &isfrom));
      PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, n, gto, PETSC_COPY_VALUES, &isto));
      PetscCall(VecScatterCreate(xtemplate, isfrom, mc->lvec, isto, &mc->color[c]));
      PetscCall(ISDestroy(&isfrom));
      PetscCall(ISDestroy(&isto));
    }
    PetscCall(PetscFree2(gfrom, gto));
    PetscCall(VecDestroy(&xtemplate));
  }

  /* rows by colour; in each row the lower colours' blocks first (a sweep from zero needs only those) */
  PetscCall(PetscCalloc1(mc->ncolors + 1, &mc->cptr));
  for (PetscInt i = 0; i < mc->nb; i++) mc->cptr[color[i] + 1]++;
  for (PetscInt c = 0; c < mc->ncolors; c++) mc->cptr[c + 1] += mc->cptr[c];
  PetscCall(PetscMalloc1(mc->ncolors + 1, &cnt));
  PetscCall(PetscArraycpy(cnt, mc->cptr, mc->ncolors + 1));
  for (PetscInt i = 0; i < mc->nb; i++) mc->crow[cnt[color[i]]++] = i;
  /* rows per colour over all ranks, for the viewer */
  for (PetscInt c = 0; c < mc->ncolors; c++) cnt[c] = mc->cptr[c + 1] - mc->cptr[c];
  PetscCall(MPIU_Allreduce(MPI_IN_PLACE, cnt, mc->ncolors, MPIU_INT, MPI_SUM, comm));
  mc->minrows = mc->ncolors ? PETSC_MAX_INT : 0;
  mc->maxrows = 0;
  for (PetscInt c = 0; c < mc->ncolors; c++) {
    mc->minrows = PetscMin(mc->minrows, cnt[c]);
    mc->maxrows = PetscMax(mc->maxrows, cnt[c]);
  }
  PetscCall(PetscFree(cnt));
  for (PetscInt i = 0; i < mc->nb; i++) {
    PetscInt lo = mc->bptr[i], hi = mc->bptr[i + 1] - 1;

    while (lo <= hi) { /* partition: lower colours to the front */
      const PetscInt J = mc->bcol[lo], cj = J < mc->nb ? color[J] : gcolor[J - mc->nb];

      PetscCheck(cj != color[i], PETSC_COMM_SELF, PETSC_ERR_PLIB, "PC hcmcsor: the colouring joins two rows of colour %" PetscInt_FMT, cj);
      if (cj < color[i]) lo++;
      else {
        mc->bcol[lo]   = mc->bcol[hi];
        mc->bcol[hi--] = J;
      }
    }
    mc->nlow[i] = lo - mc->bptr[i];
  }

  PetscCall(PetscMalloc2(9 * (mc->nb + mc->bptr[mc->nb]) + 1, &mc->val, 9 * mc->nb + 1, &mc->idiag));
  PetscCall(PartPositions(mc, Ad, NULL, NULL, &mc->dpos, &mc->nd));
  mc->no = 0;
  if (Ao) PetscCall(PartPositions(mc, Ao, ocol, garray, &mc->opos, &mc->no));
  PetscCall(PetscFree2(color, gcolor));
  PetscCall(PetscFree2(ghost, ocol));
  PetscCall(PetscFree3(mark, dnnz, onnz));
  PetscCall(PetscObjectGetId((PetscObject)P, &mc->matid));
  PetscCall(MatGetNonzeroState(P, &mc->nzstate));
  mc->ready = PETSC_TRUE;
  PetscCall(PetscLogEventEnd(HCMCSOR_Color, pc, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* The values of this matrix into the sweep's layout, and the diagonal blocks inverted */
static PetscErrorCode Refill(PC pc)
{
  PC_HCMCSOR        *mc = (PC_HCMCSOR *)pc->data;
  Mat                Ad, Ao;
  const PetscInt    *garray;
  const PetscScalar *a;
  PetscInt           rstart;

  PetscFunctionBegin;
  PetscCall(GetParts(pc->pmat, mc->baij, &Ad, &Ao, &garray));
  PetscCall(PetscArrayzero(mc->val, 9 * (mc->nb + mc->bptr[mc->nb])));
  if (mc->baij) {
    PetscScalar *v;

    PetscCall(MatSeqBAIJGetArray(Ad, &v));
    for (PetscInt k = 0; k < mc->nd; k++) mc->val[mc->dpos[k]] = v[k];
    PetscCall(MatSeqBAIJRestoreArray(Ad, &v));
    if (Ao) {
      PetscCall(MatSeqBAIJGetArray(Ao, &v));
      for (PetscInt k = 0; k < mc->no; k++) mc->val[mc->opos[k]] = v[k];
      PetscCall(MatSeqBAIJRestoreArray(Ao, &v));
    }
  } else {
    PetscCall(MatSeqAIJGetArrayRead(Ad, &a));
    for (PetscInt k = 0; k < mc->nd; k++) mc->val[mc->dpos[k]] = a[k];
    PetscCall(MatSeqAIJRestoreArrayRead(Ad, &a));
    if (Ao) {
      PetscCall(MatSeqAIJGetArrayRead(Ao, &a));
      for (PetscInt k = 0; k < mc->no; k++) mc->val[mc->opos[k]] = a[k];
      PetscCall(MatSeqAIJRestoreArrayRead(Ao, &a));
    }
  }
  PetscCall(MatGetOwnershipRange(pc->pmat, &rstart, NULL));
  for (PetscInt i = 0; i < mc->nb; i++) {
    const PetscScalar *d = mc->val + 9 * i;
    PetscScalar       *e = mc->idiag + 9 * i, det;

    e[0] = d[4] * d[8] - d[5] * d[7];
    e[1] = d[2] * d[7] - d[1] * d[8];
    e[2] = d[1] * d[5] - d[2] * d[4];
    e[3] = d[5] * d[6] - d[3] * d[8];
    e[4] = d[0] * d[8] - d[2] * d[6];
    e[5] = d[2] * d[3] - d[0] * d[5];
    e[6] = d[3] * d[7] - d[4] * d[6];
    e[7] = d[1] * d[6] - d[0] * d[7];
    e[8] = d[0] * d[4] - d[1] * d[3];
    det  = d[0] * e[0] + d[1] * e[3] + d[2] * e[6];
    PetscCheck(det != 0 && !PetscIsInfOrNanScalar(det), PETSC_COMM_SELF, PETSC_ERR_MAT_LU_ZRPVT,
               "PC hcmcsor: the 3x3 diagonal block of block row %" PetscInt_FMT " is singular (determinant %g)", rstart / 3 + i, (double)PetscRealPart(det));
    for (PetscInt k = 0; k < 9; k++) e[k] /= det;
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode PCSetUp_HCMCSOR(PC pc)
{
  PC_HCMCSOR      *mc = (PC_HCMCSOR *)pc->data;
  PetscBool        aij, baij;
  PetscInt         bs;
  PetscObjectId    id;
  PetscObjectState nz;

  PetscFunctionBegin;
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)pc))); /* a bad -pc_hcmcsor_ value read at KSPSetFromOptions */
  PetscCall(PetscObjectBaseTypeCompareAny((PetscObject)pc->pmat, &aij, MATSEQAIJ, MATMPIAIJ, ""));
  PetscCall(PetscObjectBaseTypeCompareAny((PetscObject)pc->pmat, &baij, MATSEQBAIJ, MATMPIBAIJ, ""));
  PetscCheck(aij || baij, PetscObjectComm((PetscObject)pc), PETSC_ERR_SUP,
             "-pc_type hcmcsor works on AIJ and BAIJ matrices (-mat_type aij, the default, or -mat_type baij), not on -mat_type %s",
             ((PetscObject)pc->pmat)->type_name);
  PetscCall(MatGetBlockSize(pc->pmat, &bs));
  PetscCheck(bs == 3, PetscObjectComm((PetscObject)pc), PETSC_ERR_SUP, "-pc_type hcmcsor sweeps 3x3 blocks: the matrix's block size is %" PetscInt_FMT, bs);
  PetscCall(PetscObjectGetId((PetscObject)pc->pmat, &id));
  PetscCall(MatGetNonzeroState(pc->pmat, &nz));
  if (mc->ready && (id != mc->matid || nz != mc->nzstate || baij != mc->baij)) PetscCall(PatternDestroy(mc));
  mc->baij = baij;
  if (!mc->ready) PetscCall(PatternCreate(pc));
  PetscCall(Refill(pc));
  PetscFunctionReturn(0);
}

/* Update the rows of colour c: x_i <- (1 - omega) x_i + omega A_ii^-1 (b_i - sum_j A_ij x_j). With
   zero, x is zero in this and every higher colour: only the lower colours' blocks count. */
static inline void SweepColor(const PC_HCMCSOR *mc, PetscInt c, const PetscScalar *b, PetscScalar *x, const PetscScalar *g, PetscBool zero)
{
  const PetscInt     nb    = mc->nb;
  const PetscReal    omega = mc->omega;
  const PetscScalar *off   = mc->val + 9 * nb;

  for (PetscInt k = mc->cptr[c]; k < mc->cptr[c + 1]; k++) {
    const PetscInt     i = mc->crow[k], end = zero ? mc->bptr[i] + mc->nlow[i] : mc->bptr[i + 1];
    const PetscScalar *d  = mc->idiag + 9 * i;
    PetscScalar        s0 = b[3 * i], s1 = b[3 * i + 1], s2 = b[3 * i + 2], t0, t1, t2;

    for (PetscInt e = mc->bptr[i]; e < end; e++) {
      const PetscInt     J  = mc->bcol[e];
      const PetscScalar *xj = J < nb ? x + 3 * J : g + 3 * (J - nb), *a = off + 9 * e;

      s0 -= a[0] * xj[0] + a[1] * xj[1] + a[2] * xj[2];
      s1 -= a[3] * xj[0] + a[4] * xj[1] + a[5] * xj[2];
      s2 -= a[6] * xj[0] + a[7] * xj[1] + a[8] * xj[2];
    }
    t0 = d[0] * s0 + d[1] * s1 + d[2] * s2;
    t1 = d[3] * s0 + d[4] * s1 + d[5] * s2;
    t2 = d[6] * s0 + d[7] * s1 + d[8] * s2;
    if (zero) {
      x[3 * i]     = omega * t0;
      x[3 * i + 1] = omega * t1;
      x[3 * i + 2] = omega * t2;
    } else {
      x[3 * i]     = (1 - omega) * x[3 * i] + omega * t0;
      x[3 * i + 1] = (1 - omega) * x[3 * i + 1] + omega * t1;
      x[3 * i + 2] = (1 - omega) * x[3 * i + 2] + omega * t2;
    }
  }
}

/* One colour's rows, then its new values to the ranks that hold them as ghosts */
static PetscErrorCode SweepAndSend(PC_HCMCSOR *mc, PetscInt c, Vec b, Vec x, PetscBool zero)
{
  const PetscScalar *bb, *g = NULL;
  PetscScalar       *xx;

  PetscFunctionBegin;
  PetscCall(VecGetArrayRead(b, &bb));
  PetscCall(VecGetArray(x, &xx));
  if (mc->lvec) PetscCall(VecGetArrayRead(mc->lvec, &g));
  SweepColor(mc, c, bb, xx, g, zero);
  if (mc->lvec) PetscCall(VecRestoreArrayRead(mc->lvec, &g));
  PetscCall(VecRestoreArray(x, &xx));
  PetscCall(VecRestoreArrayRead(b, &bb));
  if (mc->color) {
    PetscCall(VecScatterBegin(mc->color[c], x, mc->lvec, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(mc->color[c], x, mc->lvec, INSERT_VALUES, SCATTER_FORWARD));
  }
  PetscFunctionReturn(0);
}

/* n sweeps (forward, or forward then backward) on A x = b, from x, or from zero */
static PetscErrorCode Sweeps(PC pc, Vec b, Vec x, PetscInt n, PetscBool zero)
{
  PC_HCMCSOR *mc = (PC_HCMCSOR *)pc->data;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(HCMCSOR_Sweep, pc, b, x, 0));
  if (zero) PetscCall(VecSet(x, 0)); /* rows of a colour no rank holds stay zero */
  else if (mc->all) {
    PetscCall(VecScatterBegin(mc->all, x, mc->lvec, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(mc->all, x, mc->lvec, INSERT_VALUES, SCATTER_FORWARD));
  }
  for (PetscInt it = 0; it < n; it++) {
    for (PetscInt c = 0; c < mc->ncolors; c++) PetscCall(SweepAndSend(mc, c, b, x, (PetscBool)(zero && it == 0)));
    if (mc->symmetric)
      for (PetscInt c = mc->ncolors - 1; c >= 0; c--) PetscCall(SweepAndSend(mc, c, b, x, PETSC_FALSE));
  }
  PetscCall(PetscLogFlops((mc->symmetric ? 2.0 : 1.0) * n * (18.0 * mc->bptr[mc->nb] + 21.0 * mc->nb)));
  PetscCall(PetscLogEventEnd(HCMCSOR_Sweep, pc, b, x, 0));
  PetscFunctionReturn(0);
}

/* y = B x: -pc_hcmcsor_its sweeps from zero (Richardson with a norm takes one such per iteration: x + B (b - A x) is one sweep from x) */
static PetscErrorCode PCApply_HCMCSOR(PC pc, Vec x, Vec y)
{
  PC_HCMCSOR *mc = (PC_HCMCSOR *)pc->data;

  PetscFunctionBegin;
  PetscCall(Sweeps(pc, x, y, mc->its, PETSC_TRUE));
  PetscFunctionReturn(0);
}

/* Richardson's shortcut (no norm, no monitor): its x -pc_hcmcsor_its sweeps from y, as PCSOR does */
static PetscErrorCode PCApplyRichardson_HCMCSOR(PC pc, Vec b, Vec y, Vec w, PetscReal rtol, PetscReal abstol, PetscReal dtol, PetscInt its, PetscBool guesszero,
                                                PetscInt *outits, PCRichardsonConvergedReason *reason)
{
  PC_HCMCSOR *mc = (PC_HCMCSOR *)pc->data;

  PetscFunctionBegin;
  PetscCall(Sweeps(pc, b, y, its * mc->its, guesszero));
  *outits = its;
  *reason = PCRICHARDSON_CONVERGED_ITS;
  PetscFunctionReturn(0);
}

static PetscErrorCode PCSetFromOptions_HCMCSOR(PC pc, PetscOptionItems *PetscOptionsObject)
{
  PC_HCMCSOR *mc = (PC_HCMCSOR *)pc->data;
  MPI_Comm    comm;

  PetscFunctionBegin;
  PetscCall(PetscObjectGetComm((PetscObject)pc, &comm));
  PetscOptionsHeadBegin(PetscOptionsObject, "Multicolour block SOR (hcmcsor) options");
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-pc_hcmcsor_omega", "Relaxation factor of the multicolour SOR sweep, 0 < omega < 2", CLOTH_POSITIVE,
                             &mc->omega, NULL));
  PetscCall(
    ClothOptionsRequire((PetscBool)(mc->omega < 2), "-pc_hcmcsor_omega must be below 2 (SOR converges only for 0 < omega < 2), not %g", (double)mc->omega));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-pc_hcmcsor_its", "Sweeps per application of the preconditioner", 1, &mc->its, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-pc_hcmcsor_symmetric", "Sweep the colours forward then backward (a symmetric preconditioner, for CG)",
                             &mc->symmetric, NULL));
  {
    const PetscInt old = mc->coloring;

    PetscCall(ClothOptionsEList(PetscOptionsObject, "-pc_hcmcsor_coloring", "MatColoring of the block graph (distance 1)", Colorings,
                                PETSC_STATIC_ARRAY_LENGTH(Colorings), &mc->coloring, NULL));
    if (mc->coloring != old && mc->ready) PetscCall(PatternDestroy(mc));
  }
  PetscOptionsHeadEnd();
  PetscFunctionReturn(0);
}

static PetscErrorCode PCView_HCMCSOR(PC pc, PetscViewer viewer)
{
  PC_HCMCSOR *mc = (PC_HCMCSOR *)pc->data;
  PetscBool   ascii;

  PetscFunctionBegin;
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &ascii));
  if (!ascii) PetscFunctionReturn(0);
  PetscCall(PetscViewerASCIIPrintf(viewer, "  multicolour block (3x3) SOR, %s sweep, omega = %g, %" PetscInt_FMT " sweep%s per application\n",
                                   mc->symmetric ? "symmetric" : "forward", (double)mc->omega, mc->its, mc->its == 1 ? "" : "s"));
  if (mc->ready)
    PetscCall(PetscViewerASCIIPrintf(viewer,
                                     "  %" PetscInt_FMT " colours (MatColoring %s, distance 1), %" PetscInt_FMT " to %" PetscInt_FMT " block rows each\n",
                                     mc->ncolors, Colorings[mc->coloring], mc->minrows, mc->maxrows));
  else PetscCall(PetscViewerASCIIPrintf(viewer, "  colours: MatColoring %s, distance 1 (not computed yet)\n", Colorings[mc->coloring]));
  PetscFunctionReturn(0);
}

static PetscErrorCode PCReset_HCMCSOR(PC pc)
{
  PetscFunctionBegin;
  PetscCall(PatternDestroy((PC_HCMCSOR *)pc->data));
  PetscFunctionReturn(0);
}

static PetscErrorCode PCDestroy_HCMCSOR(PC pc)
{
  PetscFunctionBegin;
  PetscCall(PCReset_HCMCSOR(pc));
  PetscCall(PetscFree(pc->data));
  PetscFunctionReturn(0);
}

/*MC
  PCHCMCSOR - "hcmcsor": multicolour block SOR, Gauss-Seidel across ranks (see the top of this file)

  Options: -pc_hcmcsor_omega (1), -pc_hcmcsor_its (1), -pc_hcmcsor_symmetric (false), -pc_hcmcsor_coloring (greedy, jp)
M*/
static PetscErrorCode PCCreate_HCMCSOR(PC pc)
{
  PC_HCMCSOR *mc;

  PetscFunctionBegin;
  PetscCall(PetscNew(&mc));
  mc->omega                = 1.0;
  mc->its                  = 1;
  pc->data                 = mc;
  pc->ops->setup           = PCSetUp_HCMCSOR;
  pc->ops->apply           = PCApply_HCMCSOR;
  pc->ops->applyrichardson = PCApplyRichardson_HCMCSOR;
  pc->ops->setfromoptions  = PCSetFromOptions_HCMCSOR;
  pc->ops->view            = PCView_HCMCSOR;
  pc->ops->reset           = PCReset_HCMCSOR;
  pc->ops->destroy         = PCDestroy_HCMCSOR;
  PetscFunctionReturn(0);
}

/* Registers -pc_type hcmcsor and its log events; from ClothInitializePackage, once per PetscInitialize */
PetscErrorCode ClothPCRegisterHCMCSOR(void)
{
  PetscFunctionBegin;
  PetscCall(PCRegister(PCHCMCSOR, PCCreate_HCMCSOR));
  PetscCall(PetscLogEventRegister("HCMCSORColor", PC_CLASSID, &HCMCSOR_Color));
  PetscCall(PetscLogEventRegister("HCMCSORSweep", PC_CLASSID, &HCMCSOR_Sweep));
  PetscFunctionReturn(0);
}

/* The cloth's rows carry their particles' input indices, so that -pc_hcmcsor_coloring keyed colours
   them the same on any number of ranks: composed on the system matrix as "hcmcsor_keys" */
PetscErrorCode ClothSystemComposeRowKeys(Cloth cloth)
{
  Vec          keys;
  PetscScalar *k;
  PetscInt     rstart;

  PetscFunctionBegin;
  PetscCall(VecCreateMPI(PetscObjectComm((PetscObject)cloth), cloth->split->nrows_local, PETSC_DETERMINE, &keys));
  PetscCall(VecGetOwnershipRange(keys, &rstart, NULL));
  PetscCall(VecGetArray(keys, &k));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->split->prow[l] >= 0) k[cloth->split->prow[l] - rstart] = (PetscScalar)cloth->layout.input_of_global[l];
  PetscCall(VecRestoreArray(keys, &k));
  PetscCall(PetscObjectCompose((PetscObject)cloth->system->A, "hcmcsor_keys", (PetscObject)keys));
  PetscCall(VecDestroy(&keys));
  PetscFunctionReturn(0);
}
