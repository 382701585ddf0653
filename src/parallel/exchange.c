/* The set-up's moves of data between the input blocks and the owners: items sent to the ranks that
   need them (particles, springs and faces to their owners, distribute.c; graph edges, partition.c),
   counts by MPI_Alltoall and items by MPI_Alltoallv; and values fetched from the blocks that hold
   them (a PetscSF broadcast). The receiver gets them in source-rank order, each source's
   in the order it listed them, so that an order the blocks had (spring and face indices grow with
   the rank) survives the move. */
#include "parallel.h"
#include <petscsf.h>

/* n items of `unit` bytes, item k to rank dest[k]; *recv (PetscMalloc'd, *nrecv items) */
PetscErrorCode ClothExchange(MPI_Comm comm, PetscInt n, const PetscMPIInt dest[], size_t unit, const void *send, PetscInt *nrecv, void *recv)
{
  const char  *items = (const char *)send;
  char        *packed, **out = (char **)recv;
  PetscMPIInt  size, *scount, *sdispl, *rcount, *rdispl, *at;
  MPI_Datatype type;
  PetscInt64   total = 0;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(PetscCalloc5(size, &scount, size + 1, &sdispl, size, &rcount, size + 1, &rdispl, size, &at));
  for (PetscInt k = 0; k < n; k++) scount[dest[k]]++;
  for (PetscMPIInt r = 0; r < size; r++) sdispl[r + 1] = sdispl[r] + scount[r];
  PetscCall(PetscMalloc1(n * unit + 1, &packed));
  for (PetscMPIInt r = 0; r < size; r++) at[r] = sdispl[r];
  for (PetscInt k = 0; k < n; k++) PetscCall(PetscMemcpy(packed + (size_t)(at[dest[k]]++) * unit, items + (size_t)k * unit, unit));
  PetscCallMPI(MPI_Alltoall(scount, 1, MPI_INT, rcount, 1, MPI_INT, comm));
  for (PetscMPIInt r = 0; r < size; r++) total += rcount[r];
  PetscCheck(total <= PETSC_MPI_INT_MAX, PETSC_COMM_SELF, PETSC_ERR_SUP, "A rank would receive %" PetscInt64_FMT " items at set-up: use more ranks", total);
  for (PetscMPIInt r = 0; r < size; r++) rdispl[r + 1] = rdispl[r] + rcount[r];
  *nrecv = (PetscInt)total;
  PetscCall(PetscMalloc1(total * unit + 1, out));
  PetscCallMPI(MPI_Type_contiguous((PetscMPIInt)unit, MPI_BYTE, &type));
  PetscCallMPI(MPI_Type_commit(&type));
  PetscCallMPI(MPI_Alltoallv(packed, scount, sdispl, type, *out, rcount, rdispl, type, comm));
  PetscCallMPI(MPI_Type_free(&type));
  PetscCall(PetscFree(packed));
  PetscCall(PetscFree5(scount, sdispl, rcount, rdispl, at));
  PetscFunctionReturn(0);
}

/* leaf[k] = root[index[k]] of n items of `unit` bytes, the roots laid out nroots on each rank (N in
   all) and index[] their global indices: a star forest's broadcast */
PetscErrorCode ClothFetch(MPI_Comm comm, PetscInt nroots, PetscInt N, size_t unit, const void *root, PetscInt n, const PetscInt index[], void *leaf)
{
  PetscLayout  layout;
  PetscSF      sf;
  MPI_Datatype type;

  PetscFunctionBegin;
  PetscCall(PetscLayoutCreateFromSizes(comm, nroots, N, 1, &layout));
  PetscCall(PetscSFCreate(comm, &sf));
  PetscCall(PetscSFSetGraphLayout(sf, layout, n, NULL, PETSC_COPY_VALUES, index));
  PetscCallMPI(MPI_Type_contiguous((PetscMPIInt)unit, MPI_BYTE, &type));
  PetscCallMPI(MPI_Type_commit(&type));
  PetscCall(PetscSFBcastBegin(sf, type, root, leaf, MPI_REPLACE));
  PetscCall(PetscSFBcastEnd(sf, type, root, leaf, MPI_REPLACE));
  PetscCallMPI(MPI_Type_free(&type));
  PetscCall(PetscSFDestroy(&sf));
  PetscCall(PetscLayoutDestroy(&layout));
  PetscFunctionReturn(0);
}
