/* Who owns which particle, decided from the ranks' blocks of the mesh (model/block.c): no rank
   needs the whole cloth, except METIS's, which holds the graph alone.

   metis            the particle graph (springs as edges) gathered on rank 0 and split by METIS k-way
                    into one part per rank (no ParMETIS here), the parts sent back; metis_recursive
                    with recursive bisection
   ptscotch         PT-Scotch through PETSc's MatPartitioning on the graph as each rank holds it
                    (options prefix hc_: -hc_mat_partitioning_ptscotch_strategy, ...)
   grid             the grid's own rectangles: px x py blocks of columns and rows, px py = ranks,
                    chosen for the shortest cut; nothing to gather, nothing to search
   contiguous       the input order split evenly: each rank keeps its block

   Particles are then numbered so that each rank owns a contiguous range of global indices, input
   order kept within a rank; the map back to input order is kept for output and every user-facing
   index. */
#include "parallel.h"
#include <metis.h>
#include <stdlib.h>

/* The weighted partition (-hc_partition_weights implicit, cloth/balance.c): a spring with both ends
   implicit weighs this many plain ones in the cut, so that subregions cross ranks less often; for
   PT-Scotch, which balances one weight, an implicit particle weighs 1 + IMPLICIT_ROW (its explicit
   work and its row's solve, a guess of their ratio). METIS balances the two separately. */
#define IMPLICIT_EDGE 4
#define IMPLICIT_ROW  4

const char *const ClothPartitioners[] = {"default", "contiguous", "metis", "metis_recursive", "ptscotch", "grid", "ClothPartitioner", "CLOTH_PARTITION_", NULL};

/* The block's particles' neighbours (input indices) in spring order, as CSR over the block: each
   spring's ends told to the ranks whose blocks hold them. With implicit[] (per block particle),
   *wadj: each edge's weight, IMPLICIT_EDGE for a spring with both ends implicit, else 1. */
static PetscErrorCode BlockAdjacency(Cloth cloth, const PetscInt implicit[], PetscInt **xadj, PetscInt **adj, PetscInt **wadj)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscMPIInt      size, *dest;
  PetscInt        *edges, *got, ngot, *at, *ends_implicit = NULL;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  if (implicit) {
    PetscCall(PetscMalloc1(2 * mesh->ns + 1, &ends_implicit));
    PetscCall(ClothFetch(comm, mesh->np, mesh->np_global, sizeof(PetscInt), implicit, 2 * mesh->ns, mesh->ends, ends_implicit));
  }
  PetscCall(PetscMalloc2(6 * mesh->ns + 1, &edges, 2 * mesh->ns + 1, &dest));
  for (PetscInt k = 0; k < mesh->ns; k++)
    for (PetscInt e = 0; e < 2; e++) {
      edges[6 * k + 3 * e]     = mesh->ends[2 * k + e];     /* this end */
      edges[6 * k + 3 * e + 1] = mesh->ends[2 * k + 1 - e]; /* its neighbour */
      edges[6 * k + 3 * e + 2] = ends_implicit && ends_implicit[2 * k] && ends_implicit[2 * k + 1] ? IMPLICIT_EDGE : 1;
      dest[2 * k + e]          = ClothBlockOwner(mesh->np_global, size, mesh->ends[2 * k + e]);
    }
  PetscCall(PetscFree(ends_implicit));
  PetscCall(ClothExchange(comm, 2 * mesh->ns, dest, 3 * sizeof(PetscInt), edges, &ngot, &got));
  PetscCall(PetscFree2(edges, dest));
  /* received in spring order: a stable count sort by particle keeps it within each row */
  PetscCall(PetscCalloc1(mesh->np + 1, xadj));
  PetscCall(PetscMalloc1(ngot + 1, adj));
  PetscCall(PetscMalloc1(ngot + 1, wadj));
  PetscCall(PetscMalloc1(mesh->np + 1, &at));
  for (PetscInt k = 0; k < ngot; k++) (*xadj)[got[3 * k] - mesh->p0 + 1]++;
  for (PetscInt p = 0; p < mesh->np; p++) (*xadj)[p + 1] += (*xadj)[p];
  for (PetscInt p = 0; p < mesh->np; p++) at[p] = (*xadj)[p];
  for (PetscInt k = 0; k < ngot; k++) {
    const PetscInt e = at[got[3 * k] - mesh->p0]++;

    (*adj)[e]  = got[3 * k + 1];
    (*wadj)[e] = got[3 * k + 2];
  }
  PetscCall(PetscFree(at));
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}

/* METIS on rank 0 over the gathered graph: the same graph, and so the same parts, as one rank
   holding the whole cloth would give it. With implicit[], two constraints (ncon = 2): every
   particle's explicit work, and the implicit rows' solve, each balanced; implicit springs weigh
   more in the cut. */
static PetscErrorCode MetisParts(Cloth cloth, const PetscInt implicit[], PetscInt part[])
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscMPIInt      size, rank, nlocal = (PetscMPIInt)mesh->np, nedges, *counts = NULL, *displs = NULL, *ecounts = NULL, *edispls = NULL;
  PetscInt        *xadj, *adj, *wadj, *deg, *alldeg = NULL, *alladj = NULL, *allwadj = NULL, *allimp = NULL, *allpart = NULL, nedges_global;
  int              status = METIS_OK;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCall(BlockAdjacency(cloth, implicit, &xadj, &adj, &wadj));
  nedges = (PetscMPIInt)xadj[mesh->np];
  PetscCallMPI(MPIU_Allreduce(&xadj[mesh->np], &nedges_global, 1, MPIU_INT, MPI_SUM, comm));
  PetscCheck(nedges_global == 2 * mesh->ns_global, comm, PETSC_ERR_PLIB,
             "The particle graph has %" PetscInt_FMT " edge ends, not twice the %" PetscInt_FMT " springs", nedges_global, mesh->ns_global);
  PetscCall(PetscMalloc1(mesh->np + 1, &deg));
  for (PetscInt p = 0; p < mesh->np; p++) deg[p] = xadj[p + 1] - xadj[p];
  if (!rank) {
    PetscCall(PetscMalloc4(size, &counts, size + 1, &displs, size, &ecounts, size + 1, &edispls));
    PetscCall(PetscMalloc3(mesh->np_global, &alldeg, nedges_global + 1, &alladj, mesh->np_global, &allpart));
    if (implicit) PetscCall(PetscMalloc2(nedges_global + 1, &allwadj, mesh->np_global, &allimp));
  }
  PetscCallMPI(MPI_Gather(&nlocal, 1, MPI_INT, counts, 1, MPI_INT, 0, comm));
  PetscCallMPI(MPI_Gather(&nedges, 1, MPI_INT, ecounts, 1, MPI_INT, 0, comm));
  if (!rank) {
    displs[0] = edispls[0] = 0;
    for (PetscMPIInt r = 0; r < size; r++) {
      displs[r + 1]  = displs[r] + counts[r];
      edispls[r + 1] = edispls[r] + ecounts[r];
    }
  }
  PetscCallMPI(MPI_Gatherv(deg, nlocal, MPIU_INT, alldeg, counts, displs, MPIU_INT, 0, comm));
  PetscCallMPI(MPI_Gatherv(adj, nedges, MPIU_INT, alladj, ecounts, edispls, MPIU_INT, 0, comm));
  if (implicit) {
    PetscCallMPI(MPI_Gatherv(wadj, nedges, MPIU_INT, allwadj, ecounts, edispls, MPIU_INT, 0, comm));
    PetscCallMPI(MPI_Gatherv(implicit, nlocal, MPIU_INT, allimp, counts, displs, MPIU_INT, 0, comm));
  }
  PetscCall(PetscFree(deg));
  PetscCall(PetscFree(xadj));
  PetscCall(PetscFree(adj));
  PetscCall(PetscFree(wadj));
  if (!rank) {
    idx_t nv = (idx_t)mesh->np_global, ncon = implicit ? 2 : 1, np_ = size, cut = 0, options[METIS_NOPTIONS], *mxadj, *madj, *where, *vwgt = NULL,
          *adjwgt = NULL;

    PetscCall(PetscMalloc3(mesh->np_global + 1, &mxadj, nedges_global + 1, &madj, mesh->np_global, &where));
    mxadj[0] = 0;
    for (PetscInt p = 0; p < mesh->np_global; p++) mxadj[p + 1] = mxadj[p] + (idx_t)alldeg[p];
    for (PetscInt e = 0; e < nedges_global; e++) madj[e] = (idx_t)alladj[e];
    if (implicit) {
      PetscCall(PetscMalloc2(2 * mesh->np_global, &vwgt, nedges_global + 1, &adjwgt));
      for (PetscInt p = 0; p < mesh->np_global; p++) {
        vwgt[2 * p]     = 1;
        vwgt[2 * p + 1] = (idx_t)allimp[p];
      }
      for (PetscInt e = 0; e < nedges_global; e++) adjwgt[e] = (idx_t)allwadj[e];
    }
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_NUMBERING] = 0;
    options[METIS_OPTION_SEED]      = 17; /* the same partition every run */
    if (cloth->layout.partitioner == CLOTH_PARTITION_METIS_RECURSIVE)
      status = METIS_PartGraphRecursive(&nv, &ncon, mxadj, madj, vwgt, NULL, adjwgt, &np_, NULL, NULL, options, &cut, where);
    else status = METIS_PartGraphKway(&nv, &ncon, mxadj, madj, vwgt, NULL, adjwgt, &np_, NULL, NULL, options, &cut, where);
    for (PetscInt p = 0; status == METIS_OK && p < mesh->np_global; p++) allpart[p] = where[p];
    PetscCall(PetscFree3(mxadj, madj, where));
    PetscCall(PetscFree2(vwgt, adjwgt));
    PetscCall(PetscFree2(allwadj, allimp));
  }
  PetscCallMPI(MPI_Bcast(&status, 1, MPI_INT, 0, comm));
  PetscCheck(status == METIS_OK, comm, PETSC_ERR_LIB, "METIS failed to partition %" PetscInt_FMT " particles into %d parts (status %d)", mesh->np_global, size,
             status);
  PetscCallMPI(MPI_Scatterv(allpart, counts, displs, MPIU_INT, part, nlocal, MPIU_INT, 0, comm));
  if (!rank) {
    PetscCall(PetscFree3(alldeg, alladj, allpart));
    PetscCall(PetscFree4(counts, displs, ecounts, edispls));
  }
  PetscFunctionReturn(0);
}

/* PT-Scotch through MatPartitioning, on the graph each rank holds of its block; with implicit[],
   one weight per particle (IMPLICIT_ROW) and per edge (IMPLICIT_EDGE) */
static PetscErrorCode PTScotchParts(Cloth cloth, const PetscInt implicit[], PetscInt part[])
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscInt        *xadj, *adj, *wadj;
  Mat              graph;
  MatPartitioning  mp;
  IS               is;
  const PetscInt  *where;

  PetscFunctionBegin;
#if !defined(PETSC_HAVE_PTSCOTCH)
  SETERRQ(comm, PETSC_ERR_SUP, "-hc_partition ptscotch: this PETSc has no PT-Scotch; use metis or grid");
#endif
  /* Debian's PT-Scotch 7 runs threads that call MPI, which PETSc's MPI_Init does not allow: it hangs
     or crashes from 4 ranks on unless it keeps to one thread (its own variable; a user's stays) */
  PetscCheck(!setenv("SCOTCH_PTHREAD_NUMBER", "1", 0), PETSC_COMM_SELF, PETSC_ERR_SYS, "Cannot set SCOTCH_PTHREAD_NUMBER");
  PetscCall(BlockAdjacency(cloth, implicit, &xadj, &adj, &wadj));
  for (PetscInt p = 0; p < mesh->np; p++) PetscCall(PetscSortIntWithArray(xadj[p + 1] - xadj[p], adj + xadj[p], wadj + xadj[p]));
  if (!implicit) PetscCall(PetscFree(wadj));
  PetscCall(MatCreateMPIAdj(comm, mesh->np, mesh->np_global, xadj, adj, wadj, &graph)); /* it owns xadj, adj and wadj */
  PetscCall(MatPartitioningCreate(comm, &mp));
  if (implicit) {
    PetscInt *w; /* the partitioning owns it */

    PetscCall(PetscMalloc1(mesh->np, &w));
    for (PetscInt p = 0; p < mesh->np; p++) w[p] = 1 + IMPLICIT_ROW * implicit[p];
    PetscCall(MatPartitioningSetVertexWeights(mp, w));
  }
  PetscCall(PetscObjectSetOptionsPrefix((PetscObject)mp, ((PetscObject)cloth)->prefix)); /* -PREFIXhc_mat_partitioning_ */
  PetscCall(PetscObjectAppendOptionsPrefix((PetscObject)mp, "hc_"));
  PetscCall(MatPartitioningSetAdjacency(mp, graph));
  PetscCall(MatPartitioningSetType(mp, MATPARTITIONINGPTSCOTCH));
  PetscCall(MatPartitioningSetFromOptions(mp));
  PetscCall(MatPartitioningApply(mp, &is));
  PetscCall(ISGetIndices(is, &where));
  for (PetscInt p = 0; p < mesh->np; p++) part[p] = where[p];
  PetscCall(ISRestoreIndices(is, &where));
  PetscCall(ISDestroy(&is));
  PetscCall(MatPartitioningDestroy(&mp));
  PetscCall(MatDestroy(&graph));
  PetscFunctionReturn(0);
}

/* The grid's rectangles: px x py = size parts, the factorisation with the shortest cut (each
   rectangle at least one particle wide) */
static PetscErrorCode GridParts(Cloth cloth, PetscInt part[])
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  const PetscInt   nx = cloth->shape.nx, ny = cloth->shape.ny;
  PetscMPIInt      size;
  PetscInt         px = 0, best = PETSC_MAX_INT;

  PetscFunctionBegin;
  PetscCheck(!cloth->shape.mesh_file[0] && !cloth->shape.user_mesh, comm, PETSC_ERR_USER_INPUT,
             "-hc_partition grid needs the grid; a mesh file or a given mesh is partitioned with metis or ptscotch");
  PetscCallMPI(MPI_Comm_size(comm, &size));
  for (PetscInt a = 1; a <= size; a++) {
    const PetscInt b = size / a, cut = (a - 1) * ny + (b - 1) * nx;

    if (a * b == size && a <= nx && b <= ny && cut < best) {
      best = cut;
      px   = a;
    }
  }
  PetscCheck(px, comm, PETSC_ERR_USER_INPUT, "-hc_partition grid: %d ranks make no rectangles of the %" PetscInt_FMT " x %" PetscInt_FMT " grid; use metis",
             size, nx, ny);
  for (PetscInt k = 0; k < mesh->np; k++) {
    const PetscInt i = (mesh->p0 + k) % nx, j = (mesh->p0 + k) / nx, py = size / px;
    PetscInt       ci = ClothBlockOwner(nx, (PetscMPIInt)px, i), cj = ClothBlockOwner(ny, (PetscMPIInt)py, j);

    part[k] = ci + px * cj;
  }
  PetscFunctionReturn(0);
}

/* For each particle of this rank's block: part[] (the rank that will own it) and global[] (its
   global index); *n and *rstart: this rank's range of global indices. implicit[] (or NULL): the
   block's particles the initial split made implicit, which metis and ptscotch balance too. */
PetscErrorCode ClothPartition(Cloth cloth, const PetscInt implicit[], PetscInt part[], PetscInt global[], PetscInt *n, PetscInt *rstart)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscMPIInt      size, rank;
  PetscInt        *count, *before, *total, largest = 0, offset = 0;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCheck(mesh->np_global >= size, comm, PETSC_ERR_USER_INPUT,
             "%" PetscInt_FMT " particles cannot be shared by %d ranks: every rank needs at least one; use fewer ranks or a larger cloth", mesh->np_global,
             size);
  if (cloth->layout.partitioner == CLOTH_PARTITION_DEFAULT) cloth->layout.partitioner = size > 1 ? CLOTH_PARTITION_METIS : CLOTH_PARTITION_CONTIGUOUS;
  PetscCall(PetscCalloc3(size, &count, size, &before, size, &total));
  if (size > 1) {
    switch (cloth->layout.partitioner) {
    case CLOTH_PARTITION_METIS:
    case CLOTH_PARTITION_METIS_RECURSIVE: PetscCall(MetisParts(cloth, implicit, part)); break;
    case CLOTH_PARTITION_PTSCOTCH: PetscCall(PTScotchParts(cloth, implicit, part)); break;
    case CLOTH_PARTITION_GRID: PetscCall(GridParts(cloth, part)); break;
    default: break;
    }
  }
  if (cloth->layout.partitioner != CLOTH_PARTITION_CONTIGUOUS && size > 1) {
    PetscInt empty = 0;

    for (PetscInt p = 0; p < mesh->np; p++) count[part[p]]++;
    PetscCallMPI(MPIU_Allreduce(count, total, size, MPIU_INT, MPI_SUM, comm));
    for (PetscMPIInt r = 0; r < size; r++) empty += !total[r];
    if (empty) {
      /* a graph partitioner may leave parts empty on tiny graphs: fall back rather than idle a rank */
      PetscCall(PetscPrintf(comm, "hycloth: %s left %" PetscInt_FMT " of %d ranks without particles; using -hc_partition contiguous\n",
                            ClothPartitioners[cloth->layout.partitioner], empty, size));
      cloth->layout.partitioner = CLOTH_PARTITION_CONTIGUOUS;
    }
    for (PetscMPIInt r = 0; r < size; r++) count[r] = 0;
  }
  if (cloth->layout.partitioner == CLOTH_PARTITION_CONTIGUOUS || size == 1)
    for (PetscInt p = 0; p < mesh->np; p++) part[p] = rank; /* each rank keeps its block */
  /* global index: the parts in rank order, each in input order (the blocks in rank order) */
  for (PetscInt p = 0; p < mesh->np; p++) count[part[p]]++;
  PetscCallMPI(MPI_Exscan(count, before, size, MPIU_INT, MPI_SUM, comm));
  if (!rank)
    for (PetscMPIInt r = 0; r < size; r++) before[r] = 0; /* MPI_Exscan leaves rank 0's undefined */
  PetscCallMPI(MPIU_Allreduce(count, total, size, MPIU_INT, MPI_SUM, comm));
  for (PetscMPIInt r = 0; r < size; r++) {
    const PetscInt start = offset;

    offset += total[r];
    largest = PetscMax(largest, total[r]);
    if (r == rank) *rstart = start;
    before[r] += start; /* the next global index of part r in this block */
  }
  for (PetscInt p = 0; p < mesh->np; p++) global[p] = before[part[p]]++;
  *n                           = total[rank];
  cloth->layout.load_imbalance = (PetscReal)largest * size / mesh->np_global;
  PetscCall(PetscFree3(count, before, total));
  PetscFunctionReturn(0);
}
