/* Small HDF5 helpers shared by the output file (output.c) and the checkpoints (checkpoint.c).
   Every failure is a PETSc error that names the file. */
#ifndef CLOTH_H5IO_H
#define CLOTH_H5IO_H

#include "clothimpl.h"
#include <hdf5.h>

#if defined(PETSC_USE_64BIT_INDICES)
  #define H5T_NATIVE_PETSCINT H5T_NATIVE_LLONG
#else
  #define H5T_NATIVE_PETSCINT H5T_NATIVE_INT
#endif

/* an HDF5 call that returned < 0: the file, and what it failed to do */
#define ClothH5Check(cloth, call, path, what) \
  do { \
    if ((call) < 0) SETERRQ(PetscObjectComm((PetscObject)(cloth)), PETSC_ERR_FILE_WRITE, "File %s: HDF5 failed to %s (disk full, or not writable?)", path, what); \
  } while (0)

PETSC_INTERN PetscErrorCode ClothH5WriteAttribute(Cloth, const char[], hid_t, const char[], hid_t, const void *);
PETSC_INTERN PetscErrorCode ClothH5WriteStringAttribute(Cloth, const char[], hid_t, const char[], const char[]);
PETSC_INTERN PetscErrorCode ClothH5WriteNatural(Cloth, const char[], hid_t, const char[], Vec);
PETSC_INTERN PetscErrorCode ClothH5ReadNatural(Cloth, const char[], hid_t, const char[], Vec);
PETSC_INTERN PetscErrorCode ClothH5ReadAttribute(Cloth, const char[], hid_t, const char[], hid_t, void *);
PETSC_INTERN PetscErrorCode ClothH5ReadStringAttribute(Cloth, hid_t, const char[], char[], size_t);
PETSC_INTERN hid_t          ClothH5FileAccess(Cloth);

#endif
