/* Who owns which particle (partition.c), the moves of the set-up from the mesh's blocks to the
   owners (exchange.c, distribute.c), and the ghosts and their exchanges (distribute.c) */
#ifndef CLOTH_PARALLEL_H
#define CLOTH_PARALLEL_H

#include "clothimpl.h"

PETSC_INTERN PetscErrorCode ClothPartition(Cloth, const PetscInt[], PetscInt[], PetscInt[], PetscInt *, PetscInt *);
PETSC_INTERN PetscErrorCode ClothExchange(MPI_Comm, PetscInt, const PetscMPIInt[], size_t, const void *, PetscInt *, void *);
PETSC_INTERN PetscErrorCode ClothFetch(MPI_Comm, PetscInt, PetscInt, size_t, const void *, PetscInt, const PetscInt[], void *);
PETSC_INTERN PetscErrorCode ClothDistribute(Cloth, const PetscInt[]);
PETSC_INTERN PetscErrorCode ClothDistributeReset(Cloth);
PETSC_INTERN PetscErrorCode ClothGhostUpdate(Cloth, Vec);
PETSC_INTERN PetscErrorCode ClothToNatural(Cloth, Vec, Vec *);
PETSC_INTERN PetscErrorCode ClothFromNatural(Cloth, Vec, Vec);
PETSC_INTERN PetscErrorCode ClothExchangeLabels(Cloth, const PetscReal[], PetscReal[]);

#endif
