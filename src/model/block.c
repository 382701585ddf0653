/* A rank's block of the cloth in input numbering (ClothMesh in clothimpl.h): the blocks, cutting
   a whole mesh down to one, the checks of a block's particles that every rank reports alike, and
   the mesh's destructor.

   Blocks are PetscSplitOwnership's: rank r holds N / size items, one more where r < N % size,
   in rank order. The grid and a mesh file (obj.c) build their blocks directly; a mesh given
   through ClothSetParticles is whole on every rank and cut before the partition, so that after
   it no rank holds the whole cloth. */
#include "model.h"

/* The block [*start, *start + *n) of N items on this rank: the same on every rank without a word */
PetscErrorCode ClothMeshBlock(MPI_Comm comm, PetscInt N, PetscInt *start, PetscInt *n)
{
  PetscMPIInt size, rank;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  *n     = N / size + (rank < N % size);
  *start = rank * (N / size) + PetscMin(rank, N % size);
  PetscFunctionReturn(0);
}

/* What a mesh source allocated */
PetscErrorCode ClothMeshDestroy(ClothMesh *mesh)
{
  PetscFunctionBegin;
  PetscCall(PetscFree3(mesh->X, mesh->mass, mesh->pinned));
  PetscCall(PetscFree(mesh->region));
  PetscCall(PetscFree2(mesh->ends, mesh->family));
  PetscCall(PetscFree2(mesh->faces, mesh->face_group));
  for (PetscInt k = 0; k < mesh->ngroups; k++) PetscCall(PetscFree(mesh->groups[k]));
  PetscCall(PetscFree(mesh->groups));
  mesh->ngroups = 0;
  mesh->np = mesh->ns = mesh->nfaces = mesh->np_global = mesh->ns_global = mesh->nfaces_global = 0;
  mesh->p0 = mesh->s0 = mesh->f0 = 0;
  PetscFunctionReturn(0);
}

/* The whole mesh (p0 = 0, np = np_global) down to this rank's block; a block stays as it is */
PetscErrorCode ClothMeshKeepBlock(Cloth cloth, ClothMesh *mesh)
{
  MPI_Comm  comm  = PetscObjectComm((PetscObject)cloth);
  ClothMesh block = {0};

  PetscFunctionBegin;
  if (mesh->np < mesh->np_global) PetscFunctionReturn(0);
  block.np_global     = mesh->np_global;
  block.ns_global     = mesh->ns_global;
  block.nfaces_global = mesh->nfaces_global;
  block.face_size     = mesh->face_size;
  PetscCall(ClothMeshBlock(comm, block.np_global, &block.p0, &block.np));
  PetscCall(ClothMeshBlock(comm, block.ns_global, &block.s0, &block.ns));
  PetscCall(ClothMeshBlock(comm, block.nfaces_global, &block.f0, &block.nfaces));
  if (block.np == mesh->np) PetscFunctionReturn(0); /* one rank: the block is the whole */
  PetscCall(PetscMalloc3(3 * block.np, &block.X, block.np, &block.mass, block.np, &block.pinned));
  PetscCall(PetscMalloc1(block.np, &block.region));
  PetscCall(PetscMalloc2(2 * block.ns, &block.ends, block.ns, &block.family));
  PetscCall(PetscMalloc2(block.face_size * block.nfaces, &block.faces, block.nfaces, &block.face_group));
  PetscCall(PetscArraycpy(block.X, mesh->X + 3 * block.p0, 3 * block.np));
  PetscCall(PetscArraycpy(block.mass, mesh->mass + block.p0, block.np));
  PetscCall(PetscArraycpy(block.pinned, mesh->pinned + block.p0, block.np));
  PetscCall(PetscArraycpy(block.region, mesh->region + block.p0, block.np));
  PetscCall(PetscArraycpy(block.ends, mesh->ends + 2 * block.s0, 2 * block.ns));
  PetscCall(PetscArraycpy(block.family, mesh->family + block.s0, block.ns));
  PetscCall(PetscArraycpy(block.faces, mesh->faces + block.face_size * block.f0, block.face_size * block.nfaces));
  PetscCall(PetscArraycpy(block.face_group, mesh->face_group + block.f0, block.nfaces));
  block.ngroups = mesh->ngroups; /* the names go with it */
  block.groups  = mesh->groups;
  mesh->ngroups = 0;
  mesh->groups  = NULL;
  PetscCall(ClothMeshDestroy(mesh));
  *mesh = block;
  PetscFunctionReturn(0);
}

/* Every particle's mass finite and positive; the first bad one (in input order) is reported on
   every rank, whichever block holds it */
PetscErrorCode ClothMeshCheckMasses(Cloth cloth, const ClothMesh *mesh)
{
  MPI_Comm    comm  = PetscObjectComm((PetscObject)cloth);
  PetscInt    bad   = PETSC_MAX_INT, first;
  PetscReal   value = 0;
  PetscMPIInt owner;

  PetscFunctionBegin;
  for (PetscInt k = 0; k < mesh->np && bad == PETSC_MAX_INT; k++)
    if (PetscIsInfOrNanReal(mesh->mass[k]) || mesh->mass[k] <= 0) bad = mesh->p0 + k;
  PetscCallMPI(MPIU_Allreduce(&bad, &first, 1, MPIU_INT, MPI_MIN, comm));
  if (first == PETSC_MAX_INT) PetscFunctionReturn(0);
  {
    PetscMPIInt rank, mine;

    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    mine = bad == first ? rank : PETSC_MPI_INT_MAX;
    PetscCallMPI(MPIU_Allreduce(&mine, &owner, 1, MPI_INT, MPI_MIN, comm));
    if (rank == owner) value = mesh->mass[first - mesh->p0];
  }
  PetscCallMPI(MPI_Bcast(&value, 1, MPIU_REAL, owner, comm));
  SETERRQ(comm, PETSC_ERR_USER_INPUT, "particle mass must be a finite positive number, not %g (particle %" PetscInt_FMT ")", (double)value, first);
}
