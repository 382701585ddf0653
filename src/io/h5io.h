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

/* An HDF5 call that returned < 0, checked on every rank together: a write can fail on one rank
   alone (its own rows, or rank 0's metadata), and a rank that stopped by itself would leave the
   others waiting in the next collective call */
#define ClothH5Check(cloth, call, path, what) PetscCall(ClothH5Failed(cloth, (PetscBool)((call) < 0), path, what, "disk full, or not writable?"))

PETSC_INTERN PetscErrorCode ClothH5Failed(Cloth, PetscBool, const char[], const char[], const char[]);
PETSC_INTERN PetscErrorCode ClothH5WriteAttribute(Cloth, const char[], hid_t, const char[], hid_t, const void *);
PETSC_INTERN PetscErrorCode ClothH5WriteStringAttribute(Cloth, const char[], hid_t, const char[], const char[]);
PETSC_INTERN PetscErrorCode ClothH5WriteNatural(Cloth, const char[], hid_t, const char[], Vec);
PETSC_INTERN PetscErrorCode ClothH5ReadNatural(Cloth, const char[], hid_t, const char[], Vec);
PETSC_INTERN PetscErrorCode ClothH5ReadAttribute(Cloth, const char[], hid_t, const char[], hid_t, void *);
PETSC_INTERN PetscErrorCode ClothH5ReadStringAttribute(Cloth, hid_t, const char[], char[], size_t);
PETSC_INTERN herr_t         ClothH5Close(hid_t);
PETSC_INTERN hid_t          ClothH5FileAccess(Cloth);
PETSC_INTERN hid_t          ClothH5FileCreation(void);
PETSC_INTERN PetscErrorCode ClothH5Checksum(Cloth, const void *, size_t, unsigned *);
PETSC_INTERN PetscErrorCode ClothH5WriteChecksum(Cloth, const char[], hid_t, const void *, size_t);
PETSC_INTERN PetscErrorCode ClothH5VerifyChecksum(Cloth, const char[], hid_t, const char[], const void *, size_t);

/* The attribute of every dataset hycloth writes: zlib's CRC-32 of its data (docs/output.md) */
#define CLOTH_H5_CHECKSUM "crc32"

#endif
