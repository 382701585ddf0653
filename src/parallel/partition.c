/* Who owns which particle. `metis` partitions the particle graph (springs as edges) with METIS
   k-way into one part per rank, `metis_recursive` with recursive bisection, `contiguous` splits the
   input order evenly. Particles are then renumbered so that each rank owns a contiguous range of
   global indices (input order kept within a rank); the map back to input order is kept for output
   and every user-facing index. METIS runs on rank 0 (no ParMETIS here) and the parts are broadcast. */
#include "parallel.h"
#include <metis.h>

const char *const ClothPartitioners[] = {"default", "contiguous", "metis", "metis_recursive", "ClothPartitioner", "CLOTH_PARTITION_", NULL};

static PetscErrorCode MetisParts(Cloth cloth, PetscMPIInt nparts, PetscInt part[])
{
  const ClothMesh *mesh = &cloth->mesh;
  idx_t            nv = (idx_t)mesh->np, ncon = 1, np_ = nparts, cut = 0, options[METIS_NOPTIONS], *xadj, *adj, *where;
  PetscInt        *deg;
  int              status;

  PetscFunctionBegin;
  PetscCall(PetscCalloc1(mesh->np, &deg));
  for (PetscInt s = 0; s < mesh->ns; s++) {
    deg[mesh->ends[2 * s]]++;
    deg[mesh->ends[2 * s + 1]]++;
  }
  PetscCall(PetscMalloc3(mesh->np + 1, &xadj, 2 * mesh->ns, &adj, mesh->np, &where));
  xadj[0] = 0;
  for (PetscInt p = 0; p < mesh->np; p++) xadj[p + 1] = xadj[p] + deg[p];
  for (PetscInt p = 0; p < mesh->np; p++) deg[p] = xadj[p];
  for (PetscInt s = 0; s < mesh->ns; s++) {
    const PetscInt a = mesh->ends[2 * s], b = mesh->ends[2 * s + 1];

    adj[deg[a]++] = b;
    adj[deg[b]++] = a;
  }
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_NUMBERING] = 0;
  options[METIS_OPTION_SEED]      = 17; /* the same partition every run */
  if (cloth->layout.partitioner == CLOTH_PARTITION_METIS_RECURSIVE)
    status = METIS_PartGraphRecursive(&nv, &ncon, xadj, adj, NULL, NULL, NULL, &np_, NULL, NULL, options, &cut, where);
  else status = METIS_PartGraphKway(&nv, &ncon, xadj, adj, NULL, NULL, NULL, &np_, NULL, NULL, options, &cut, where);
  for (PetscInt p = 0; status == METIS_OK && p < mesh->np; p++) part[p] = where[p];
  PetscCall(PetscFree3(xadj, adj, where));
  PetscCall(PetscFree(deg));
  PetscCheck(status == METIS_OK, PETSC_COMM_SELF, PETSC_ERR_LIB, "METIS failed to partition %" PetscInt_FMT " particles into %d parts (status %d)", mesh->np,
             nparts, status);
  PetscFunctionReturn(0);
}

/* global_of_input[p]: the global index of input particle p; *n and *rstart: this rank's range */
PetscErrorCode ClothPartition(Cloth cloth, PetscInt global_of_input[], PetscInt *n, PetscInt *rstart)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscMPIInt      size, rank;
  PetscInt        *part, *count, *offset, largest = 0;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCheck(mesh->np >= size, comm, PETSC_ERR_USER_INPUT,
             "%" PetscInt_FMT " particles cannot be shared by %d ranks: every rank needs at least one; use fewer ranks or a larger cloth", mesh->np, size);
  if (cloth->layout.partitioner == CLOTH_PARTITION_DEFAULT) cloth->layout.partitioner = size > 1 ? CLOTH_PARTITION_METIS : CLOTH_PARTITION_CONTIGUOUS;
  PetscCall(PetscMalloc1(mesh->np, &part));
  PetscCall(PetscCalloc2(size, &count, size + 1, &offset));
  if (cloth->layout.partitioner != CLOTH_PARTITION_CONTIGUOUS && size > 1) {
    PetscInt empty = 0;

    if (!rank) PetscCall(MetisParts(cloth, size, part));
    PetscCallMPI(MPI_Bcast(part, (PetscMPIInt)mesh->np, MPIU_INT, 0, comm));
    for (PetscInt p = 0; p < mesh->np; p++) count[part[p]]++;
    for (PetscMPIInt r = 0; r < size; r++) empty += !count[r];
    if (empty) {
      /* METIS may leave parts empty on tiny graphs: fall back rather than idle a rank */
      PetscCall(PetscPrintf(comm, "hycloth: %s left %" PetscInt_FMT " of %d ranks without particles; using -hc_partition contiguous\n",
                            ClothPartitioners[cloth->layout.partitioner], empty, size));
      cloth->layout.partitioner = CLOTH_PARTITION_CONTIGUOUS;
    }
    for (PetscMPIInt r = 0; r < size; r++) count[r] = 0;
  }
  if (cloth->layout.partitioner == CLOTH_PARTITION_CONTIGUOUS || size == 1) {
    for (PetscMPIInt r = 0, p = 0; r < size; r++) {
      PetscInt nr = mesh->np / size + (r < mesh->np % size);

      for (PetscInt k = 0; k < nr; k++) part[p++] = r;
    }
  }
  for (PetscInt p = 0; p < mesh->np; p++) count[part[p]]++;
  for (PetscMPIInt r = 0; r < size; r++) {
    offset[r + 1] = offset[r] + count[r];
    largest       = PetscMax(largest, count[r]);
  }
  for (PetscInt p = 0; p < mesh->np; p++) global_of_input[p] = offset[part[p]]++;
  *n                     = count[rank];
  *rstart                = offset[rank] - count[rank];
  cloth->layout.edge_cut = 0;
  for (PetscInt s = 0; s < mesh->ns; s++) cloth->layout.edge_cut += part[mesh->ends[2 * s]] != part[mesh->ends[2 * s + 1]];
  cloth->layout.load_imbalance = (PetscReal)largest * size / mesh->np;
  PetscCall(PetscFree(part));
  PetscCall(PetscFree2(count, offset));
  PetscFunctionReturn(0);
}
