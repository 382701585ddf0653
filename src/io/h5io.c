/* HDF5 helpers shared by the output file and the checkpoints: attributes, and block vectors
   written and read in input particle order, each rank its own rows through MPI-IO. */
#include "h5io.h"
#include "parallel/parallel.h"

/* File access through MPI-IO on the cloth's communicator; our own messages name the file, so
   HDF5's error stack printing is off. The metadata cache never evicts, so the file's metadata
   changes on disk only when we flush it (every output step): a run killed between flushes
   leaves the file exactly as the last flush wrote it, not half-updated by an eviction. */
hid_t ClothH5FileAccess(Cloth cloth)
{
  hid_t               fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5AC_cache_config_t mdc;

  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
  H5Pset_fapl_mpio(fapl, PetscObjectComm((PetscObject)cloth), MPI_INFO_NULL);
  mdc.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  if (H5Pget_mdc_config(fapl, &mdc) >= 0) {
    mdc.evictions_enabled     = 0; /* HDF5 requires automatic resizing off with it */
    mdc.incr_mode             = H5C_incr__off;
    mdc.flash_incr_mode       = H5C_flash_incr__off;
    mdc.decr_mode             = H5C_decr__off;
    mdc.dirty_bytes_threshold = 16 * 1024 * 1024; /* parallel: no collective metadata write between flushes */
    if (H5Pset_mdc_config(fapl, &mdc) < 0) PetscCallAbort(PETSC_COMM_SELF, PetscInfo(cloth, "HDF5 refused the metadata cache settings; evictions stay on\n"));
  }
  return fapl;
}

PetscErrorCode ClothH5Failed(Cloth cloth, PetscBool failed, const char path[], const char what[], const char hint[])
{
  PetscBool any;

  PetscFunctionBegin;
  PetscCall(MPIU_Allreduce(&failed, &any, 1, MPIU_BOOL, MPI_LOR, PetscObjectComm((PetscObject)cloth)));
  PetscCheck(!any, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_WRITE, "File %s: HDF5 failed to %s (%s)", path, what, hint);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothH5WriteAttribute(Cloth cloth, const char path[], hid_t obj, const char name[], hid_t type, const void *value)
{
  hid_t space, attr;

  PetscFunctionBegin;
  space = H5Screate(H5S_SCALAR);
  if (H5Aexists(obj, name) > 0) attr = H5Aopen(obj, name, H5P_DEFAULT);
  else attr = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  ClothH5Check(cloth, attr, path, "create an attribute");
  ClothH5Check(cloth, H5Awrite(attr, type, value), path, "write an attribute");
  H5Aclose(attr);
  H5Sclose(space);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothH5WriteStringAttribute(Cloth cloth, const char path[], hid_t obj, const char name[], const char value[])
{
  hid_t type = H5Tcopy(H5T_C_S1);

  PetscFunctionBegin;
  H5Tset_size(type, strlen(value) + 1);
  if (H5Aexists(obj, name) > 0) H5Adelete(obj, name); /* its length may differ */
  PetscCall(ClothH5WriteAttribute(cloth, path, obj, name, type, value));
  H5Tclose(type);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothH5ReadAttribute(Cloth cloth, const char path[], hid_t obj, const char name[], hid_t type, void *value)
{
  hid_t attr;

  PetscFunctionBegin;
  PetscCheck(H5Aexists(obj, name) > 0, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_UNEXPECTED,
             "File %s has no attribute '%s': it was not written by this version of hycloth, or is damaged", path, name);
  attr = H5Aopen(obj, name, H5P_DEFAULT);
  PetscCheck(attr >= 0 && H5Aread(attr, type, value) >= 0, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_READ, "File %s: cannot read the attribute '%s'",
             path, name);
  H5Aclose(attr);
  PetscFunctionReturn(0);
}

/* A fixed-length string attribute, or "" when there is none (or it is of another kind) */
PetscErrorCode ClothH5ReadStringAttribute(Cloth cloth, hid_t obj, const char name[], char value[], size_t len)
{
  hid_t  attr, type;
  size_t size;
  char  *buf;

  PetscFunctionBegin;
  value[0] = 0;
  if (H5Aexists(obj, name) <= 0) PetscFunctionReturn(0);
  attr = H5Aopen(obj, name, H5P_DEFAULT);
  type = H5Aget_type(attr);
  if (H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type)) {
    size = H5Tget_size(type);
    PetscCall(PetscCalloc1(size + 1, &buf));
    if (H5Aread(attr, type, buf) >= 0) PetscCall(PetscStrncpy(value, buf, len));
    PetscCall(PetscFree(buf));
  }
  H5Tclose(type);
  H5Aclose(attr);
  PetscFunctionReturn(0);
}

/* Block vector v (3 per particle, this rank's own) into group/name as (np, 3) in input order */
PetscErrorCode ClothH5WriteNatural(Cloth cloth, const char path[], hid_t group, const char name[], Vec v)
{
  const PetscScalar *a;
  PetscInt           lo, hi;
  hsize_t            dims[2] = {(hsize_t)cloth->layout.np_global, 3}, start[2], count[2];
  hid_t              fspace, mspace, dset, dxpl;

  PetscFunctionBegin;
  PetscCall(VecScatterBegin(cloth->layout.to_natural, v, cloth->layout.natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(cloth->layout.to_natural, v, cloth->layout.natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecGetOwnershipRange(cloth->layout.natural, &lo, &hi));
  start[0] = lo / 3;
  start[1] = 0;
  count[0] = (hi - lo) / 3;
  count[1] = 3;
  fspace   = H5Screate_simple(2, dims, NULL);
  dset     = H5Dcreate2(group, name, H5T_NATIVE_DOUBLE, fspace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ClothH5Check(cloth, dset, path, "create a dataset");
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, NULL, count, NULL);
  mspace = H5Screate_simple(2, count, NULL);
  dxpl   = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  PetscCall(VecGetArrayRead(cloth->layout.natural, &a));
  ClothH5Check(cloth, H5Dwrite(dset, H5T_NATIVE_DOUBLE, mspace, fspace, dxpl, a), path, "write a dataset");
  PetscCall(VecRestoreArrayRead(cloth->layout.natural, &a));
  H5Pclose(dxpl);
  H5Sclose(mspace);
  H5Sclose(fspace);
  H5Dclose(dset);
  PetscFunctionReturn(0);
}

/* The reverse: group/name, (np, 3) in input order, into this rank's own part of v */
PetscErrorCode ClothH5ReadNatural(Cloth cloth, const char path[], hid_t group, const char name[], Vec v)
{
  MPI_Comm     comm = PetscObjectComm((PetscObject)cloth);
  PetscScalar *a;
  PetscInt     lo, hi;
  hsize_t      dims[2] = {0, 0}, start[2], count[2];
  hid_t        fspace, mspace, dset, dxpl;
  herr_t       err;

  PetscFunctionBegin;
  PetscCheck(H5Lexists(group, name, H5P_DEFAULT) > 0, comm, PETSC_ERR_FILE_UNEXPECTED, "File %s has no dataset '%s'", path, name);
  dset   = H5Dopen2(group, name, H5P_DEFAULT);
  fspace = H5Dget_space(dset);
  PetscCheck(H5Sget_simple_extent_ndims(fspace) == 2, comm, PETSC_ERR_FILE_UNEXPECTED, "File %s: dataset '%s' is not 2-dimensional", path, name);
  H5Sget_simple_extent_dims(fspace, dims, NULL);
  PetscCheck(dims[0] == (hsize_t)cloth->layout.np_global && dims[1] == 3, comm, PETSC_ERR_FILE_UNEXPECTED,
             "File %s: dataset '%s' is %d x %d, this cloth needs %d x 3", path, name, (int)dims[0], (int)dims[1], (int)cloth->layout.np_global);
  PetscCall(VecGetOwnershipRange(cloth->layout.natural, &lo, &hi));
  start[0] = lo / 3;
  start[1] = 0;
  count[0] = (hi - lo) / 3;
  count[1] = 3;
  H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, NULL, count, NULL);
  mspace = H5Screate_simple(2, count, NULL);
  dxpl   = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  PetscCall(VecGetArray(cloth->layout.natural, &a));
  err = H5Dread(dset, H5T_NATIVE_DOUBLE, mspace, fspace, dxpl, a);
  PetscCall(VecRestoreArray(cloth->layout.natural, &a));
  PetscCall(ClothH5Failed(cloth, (PetscBool)(err < 0), path, "read a dataset", "is the file damaged?"));
  H5Pclose(dxpl);
  H5Sclose(mspace);
  H5Sclose(fspace);
  H5Dclose(dset);
  PetscCall(VecScatterBegin(cloth->layout.to_natural, cloth->layout.natural, v, INSERT_VALUES, SCATTER_REVERSE));
  PetscCall(VecScatterEnd(cloth->layout.to_natural, cloth->layout.natural, v, INSERT_VALUES, SCATTER_REVERSE));
  PetscFunctionReturn(0);
}

/* Close the file and whatever an error path left open in it (a group, a dataset, an attribute):
   with objects open, the MPI-IO driver would not close it, and its memory would stay */
herr_t ClothH5Close(hid_t file)
{
  const unsigned types = H5F_OBJ_LOCAL | H5F_OBJ_DATASET | H5F_OBJ_GROUP | H5F_OBJ_DATATYPE | H5F_OBJ_ATTR;
  ssize_t        n     = H5Fget_obj_count(file, types);
  hid_t          ids[64];

  while (n > 0) { /* in batches, without allocating: this runs on error paths */
    n = H5Fget_obj_ids(file, types, PETSC_STATIC_ARRAY_LENGTH(ids), ids);
    for (ssize_t i = 0; i < n; i++) {
      if (H5Iget_type(ids[i]) == H5I_ATTR) H5Aclose(ids[i]);
      else H5Oclose(ids[i]);
    }
    if (n > 0) n = H5Fget_obj_count(file, types);
  }
  return H5Fclose(file);
}
