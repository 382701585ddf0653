/* What the object's own files (cloth.c, run.c, view.c, accessors.c, balance.c) share */
#ifndef CLOTH_CLOTH_H
#define CLOTH_CLOTH_H

#include "clothimpl.h"

PETSC_INTERN PetscLogStage  CLOTH_StageFirst, CLOTH_StageSteps;
PETSC_INTERN PetscErrorCode ClothInitialEnergies(Cloth);
PETSC_INTERN PetscErrorCode ClothBalanceSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothRebalance(Cloth, PetscReal *);

#endif
