/* The run's files: the HDF5 and XDMF output (output.c) and checkpoints and restart (checkpoint.c),
   with the HDF5 helpers they share (h5io.h), and the check that what the run writes spares its
   inputs and special files (paths.c) */
#ifndef CLOTH_IO_H
#define CLOTH_IO_H

#include "clothimpl.h"

PETSC_INTERN PetscErrorCode ClothOutputOpen(Cloth);
PETSC_INTERN PetscErrorCode ClothOutputStats(Cloth);
PETSC_INTERN PetscErrorCode ClothOutputStep(Cloth);
PETSC_INTERN PetscErrorCode ClothOutputClose(Cloth, PetscBool);

PETSC_INTERN PetscErrorCode ClothCheckpointWrite(Cloth);
PETSC_INTERN PetscErrorCode ClothRestartRead(Cloth);
PETSC_INTERN PetscErrorCode ClothResumeCompare(Cloth, const char[], const char[], PetscMPIInt, char[], size_t);

PETSC_INTERN PetscErrorCode ClothPathsCheck(Cloth);

#endif
