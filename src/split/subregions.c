/* The independent subregions of this step's split: connected components of the implicit spring
   graph over the implicit particles (METHOD.md), counted in parallel, each particle's subregion, and which of them cross ranks */
#include "split.h"
#include "parallel/parallel.h"

static PetscInt Find(PetscInt *parent, PetscInt i)
{
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i         = parent[i];
  }
  return i;
}

/* Connected components of the implicit spring graph over the implicit particles, in parallel:
   union-find on each rank's springs, then the smallest row number of each component spreads
   across ranks through the ghosts until nothing changes. Pinned particles are no node: two
   regions that meet only at a pin are independent. Counts the components, the largest one's
   particles, and those that cross ranks (a member has an implicit spring to another rank's). */
PetscErrorCode ClothCountSubregions(Cloth cloth, ClothSubregionReport *report)
{
  const PetscInt     nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt          *parent, roots          = 0;
  PetscReal         *label, *local, *best, max;
  PetscBool          changed = PETSC_TRUE, *boundary;
  Vec                size, cross;
  PetscInt           rlo, rhi, ncross = 0;
  const PetscScalar *sz, *cr;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Subregions, cloth, 0, 0, 0));
  PetscCall(PetscMalloc5(nt, &parent, nl, &label, nt, &local, nt, &best, nl, &boundary));
  for (PetscInt l = 0; l < nl; l++) {
    label[l]    = cloth->split->row[l];
    boundary[l] = PETSC_FALSE;
  }
  PetscCall(ClothExchangeLabels(cloth, label, local));
  for (PetscInt l = 0; l < nt; l++) parent[l] = l;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    if (cloth->split->implicit[s] && cloth->split->implicit_particle[a] && cloth->split->implicit_particle[b]) {
      const PetscInt ra = Find(parent, a), rb = Find(parent, b);

      if (ra != rb) parent[PetscMax(ra, rb)] = PetscMin(ra, rb);
      if (a < nl && b >= nl) boundary[a] = PETSC_TRUE;
      if (b < nl && a >= nl) boundary[b] = PETSC_TRUE;
    }
  }
  while (changed) {
    PetscBool mine = PETSC_FALSE;

    for (PetscInt l = 0; l < nt; l++) best[l] = PETSC_MAX_REAL;
    for (PetscInt l = 0; l < nt; l++)
      if (cloth->split->implicit_particle[l]) best[Find(parent, l)] = PetscMin(best[Find(parent, l)], local[l]);
    for (PetscInt l = 0; l < nl; l++) {
      if (!cloth->split->implicit_particle[l]) continue;
      if (best[Find(parent, l)] < label[l]) {
        label[l] = best[Find(parent, l)];
        mine     = PETSC_TRUE;
      }
    }
    PetscCallMPI(MPIU_Allreduce(&mine, &changed, 1, MPIU_BOOL, MPI_LOR, PetscObjectComm((PetscObject)cloth)));
    if (changed) PetscCall(ClothExchangeLabels(cloth, label, local));
  }
  for (PetscInt l = 0; l < nl; l++)
    if (cloth->split->implicit_particle[l] && label[l] == cloth->split->row[l]) roots++;
  PetscCallMPI(MPIU_Allreduce(&roots, &report->count, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  {
    /* the subregions with particles here: the distinct labels of this rank's implicit particles,
       sorted by a timsort (PETSc's quicksorts take quadratic time on the one label of a cloth
       that is one subregion); parent is free by now */
    PetscInt n = 0, distinct = 0, mine[2], all[2];

    for (PetscInt l = 0; l < nl; l++)
      if (cloth->split->implicit_particle[l]) parent[n++] = (PetscInt)label[l];
    PetscCall(PetscIntSortSemiOrdered(n, parent));
    for (PetscInt k = 0; k < n; k++) distinct += !k || parent[k] != parent[k - 1];
    mine[0] = distinct;
    mine[1] = -distinct;
    PetscCallMPI(MPIU_Allreduce(mine, all, 2, MPIU_INT, MPI_MAX, PetscObjectComm((PetscObject)cloth)));
    report->per_rank[0] = -all[1];
    report->per_rank[1] = all[0];
  }

  /* sizes and crossings, gathered at each component's root row */
  PetscCall(VecCreateMPI(PetscObjectComm((PetscObject)cloth), cloth->split->nrows_local, PETSC_DETERMINE, &size));
  PetscCall(VecDuplicate(size, &cross));
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt root = (PetscInt)label[l];

    if (!cloth->split->implicit_particle[l]) continue;
    PetscCall(VecSetValue(size, root, 1.0, ADD_VALUES));
    if (boundary[l]) PetscCall(VecSetValue(cross, root, 1.0, ADD_VALUES));
  }
  PetscCall(VecAssemblyBegin(size));
  PetscCall(VecAssemblyBegin(cross));
  PetscCall(VecAssemblyEnd(size));
  PetscCall(VecAssemblyEnd(cross));
  PetscCall(VecMax(size, NULL, &max));
  report->largest = (PetscInt)max;
  PetscCall(VecGetOwnershipRange(cross, &rlo, &rhi));
  PetscCall(VecGetArrayRead(cross, &cr));
  PetscCall(VecGetArrayRead(size, &sz));
  for (PetscInt i = 0; i < rhi - rlo; i++) ncross += sz[i] > 0 && cr[i] > 0;
  /* a component whose root is on another rank crosses; one rooted here crosses if its count says so */
  for (PetscInt l = 0; l < nl; l++) {
    const PetscInt root = (PetscInt)label[l];

    cloth->split->crossing[l]  = (PetscBool)(cloth->split->implicit_particle[l] && (root < rlo || root >= rhi || cr[root - rlo] > 0));
    cloth->split->subregion[l] = cloth->split->implicit_particle[l] ? root : -1;
  }
  PetscCall(VecRestoreArrayRead(size, &sz));
  PetscCall(VecRestoreArrayRead(cross, &cr));
  PetscCallMPI(MPIU_Allreduce(&ncross, &report->crossing, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  PetscCall(VecDestroy(&size));
  PetscCall(VecDestroy(&cross));
  PetscCall(PetscFree5(parent, label, local, best, boundary));
  PetscCall(PetscLogEventEnd(CLOTH_Subregions, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}
