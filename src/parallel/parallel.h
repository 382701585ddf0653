/* Who owns which particle (partition.c), and the ghosts and their exchanges (distribute.c) */
#ifndef CLOTH_PARALLEL_H
#define CLOTH_PARALLEL_H

#include "clothimpl.h"

PETSC_INTERN PetscErrorCode ClothPartition(Cloth, PetscInt[], PetscInt *, PetscInt *);
PETSC_INTERN PetscErrorCode ClothDistribute(Cloth);
PETSC_INTERN PetscErrorCode ClothLayoutDestroy(ClothLayout *);
PETSC_INTERN PetscErrorCode ClothGhostUpdate(Cloth, Vec);
PETSC_INTERN PetscErrorCode ClothExchangeLabels(Cloth, const PetscReal[], PetscReal[]);

#endif
