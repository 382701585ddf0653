/* HDF5 helpers shared by the output file and the checkpoints: attributes, block vectors
   written and read in input particle order, each rank its own rows through MPI-IO, and the
   checksum every dataset carries. */
#include "h5io.h"
#include "parallel/parallel.h"
#include <zlib.h>

/* File access through MPI-IO on the cloth's communicator; our own messages name the file, so
   HDF5's error stack printing is off. The metadata cache never evicts, so the file's metadata
   changes on disk only when we flush it (every output step): a run killed between flushes
   leaves the file exactly as the last flush wrote it, not half-updated by an eviction.
   The file format is HDF5 1.8's, whose object headers (attributes, links, dataset layouts) carry
   a checksum that HDF5 checks on every read; the default, oldest format has none, so a flipped
   byte there read back as a wrong value, or crashed the reader. 1.10's format would also checksum
   chunk indexes, but marks a file open for writing in its superblock and then refuses to open a
   file whose run was killed. */
hid_t ClothH5FileAccess(Cloth cloth)
{
  hid_t               fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5AC_cache_config_t mdc;

  H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
  H5Pset_fapl_mpio(fapl, PetscObjectComm((PetscObject)cloth), MPI_INFO_NULL);
  if (H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_V18) < 0) PetscCallAbort(PETSC_COMM_SELF, PetscInfo(cloth, "HDF5 refused the 1.8 file format\n"));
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

/* A fixed-length string attribute, or "" when there is none (or it is of another kind); one
   that HDF5 cannot read (a damaged file) reads as a value that says so, which the callers'
   messages then show */
PetscErrorCode ClothH5ReadStringAttribute(Cloth cloth, hid_t obj, const char name[], char value[], size_t len)
{
  const char *unreadable = "(unreadable: is the file damaged?)";
  hid_t       attr, type;
  size_t      size;
  char       *buf;
  htri_t      exists = H5Aexists(obj, name);

  PetscFunctionBegin;
  value[0] = 0;
  if (exists < 0) PetscCall(PetscStrncpy(value, unreadable, len));
  if (exists <= 0) PetscFunctionReturn(0);
  attr = H5Aopen(obj, name, H5P_DEFAULT);
  type = H5Aget_type(attr);
  if (attr < 0 || type < 0) PetscCall(PetscStrncpy(value, unreadable, len));
  else if (H5Tget_class(type) == H5T_STRING && !H5Tis_variable_str(type)) {
    size = H5Tget_size(type);
    PetscCall(PetscCalloc1(size + 1, &buf));
    PetscCall(PetscStrncpy(value, H5Aread(attr, type, buf) >= 0 ? buf : unreadable, len));
    PetscCall(PetscFree(buf));
  }
  H5Tclose(type);
  H5Aclose(attr);
  PetscFunctionReturn(0);
}

/* zlib's CRC-32 (Python's zlib.crc32) of a dataset's data written in row blocks, rank 0's rows
   first: each rank's CRC of its own bytes (none: no bytes), combined in rank order, the same on
   every rank; *crc comes in as the CRC of the data before (0: none) and goes out as the whole's.
   A CRC of the data as the reader gets it, not HDF5's Fletcher-32 filter: that one is
   kept per chunk, and the Fletcher-32 of zeros is zero, so a chunk zeroed with its checksum (a
   block the file system lost) read back as valid zeros; and it cannot see a chunk index that
   points at the wrong chunk or at none (HDF5 then gives the fill value, zeros, without error). */
PetscErrorCode ClothH5Checksum(Cloth cloth, const void *local, size_t bytes, unsigned *crc)
{
  MPI_Comm      comm = PetscObjectComm((PetscObject)cloth);
  unsigned long mine[2], *all, whole = *crc;
  PetscMPIInt   size;

  PetscFunctionBegin;
  mine[0] = bytes ? crc32_z(0L, (const Bytef *)local, bytes) : 0;
  mine[1] = bytes;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(PetscMalloc1(2 * size, &all));
  PetscCallMPI(MPI_Allgather(mine, 2, MPI_UNSIGNED_LONG, all, 2, MPI_UNSIGNED_LONG, comm));
  for (PetscMPIInt r = 0; r < size; r++) whole = crc32_combine(whole, all[2 * r], (z_off_t)all[2 * r + 1]);
  *crc = (unsigned)whole;
  PetscCall(PetscFree(all));
  PetscFunctionReturn(0);
}

/* The checksum of dset's data, this rank's part of it in local, as its attribute crc32 */
PetscErrorCode ClothH5WriteChecksum(Cloth cloth, const char path[], hid_t dset, const void *local, size_t bytes)
{
  unsigned crc = 0;

  PetscFunctionBegin;
  PetscCall(ClothH5Checksum(cloth, local, bytes, &crc));
  PetscCall(ClothH5WriteAttribute(cloth, path, dset, CLOTH_H5_CHECKSUM, H5T_NATIVE_UINT, &crc));
  PetscFunctionReturn(0);
}

/* The data just read (this rank's part in local) against dset's checksum: an error naming the
   file and the dataset when they differ. A dataset without one (written by a hycloth before
   checksums) is taken as it is. */
PetscErrorCode ClothH5VerifyChecksum(Cloth cloth, const char path[], hid_t dset, const char name[], const void *local, size_t bytes)
{
  unsigned crc = 0, stored;

  PetscFunctionBegin;
  if (H5Aexists(dset, CLOTH_H5_CHECKSUM) <= 0) PetscFunctionReturn(0);
  PetscCall(ClothH5ReadAttribute(cloth, path, dset, CLOTH_H5_CHECKSUM, H5T_NATIVE_UINT, &stored));
  PetscCall(ClothH5Checksum(cloth, local, bytes, &crc));
  PetscCheck(crc == stored, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_UNEXPECTED,
             "File %s is damaged: the data of dataset '%s' does not match its checksum (crc32 %08x, read back as %08x)", path, name, stored, crc);
  PetscFunctionReturn(0);
}

/* Block vector v (3 per particle, this rank's own) into group/name as (np, 3) in input order,
   with its checksum */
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
  PetscCall(ClothH5WriteChecksum(cloth, path, dset, a, (size_t)(hi - lo) * sizeof(double)));
  PetscCall(VecRestoreArrayRead(cloth->layout.natural, &a));
  H5Pclose(dxpl);
  H5Sclose(mspace);
  H5Sclose(fspace);
  H5Dclose(dset);
  PetscFunctionReturn(0);
}

/* The reverse: group/name, (np, 3) in input order, into this rank's own part of v, checked
   against its checksum */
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
  dset = H5Dopen2(group, name, H5P_DEFAULT);
  PetscCheck(dset >= 0, comm, PETSC_ERR_FILE_READ, "File %s is damaged: HDF5 cannot open its dataset '%s'", path, name);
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
  PetscCall(ClothH5Failed(cloth, (PetscBool)(err < 0), path, "read a dataset", "is the file damaged?"));
  PetscCall(ClothH5VerifyChecksum(cloth, path, dset, name, a, (size_t)(hi - lo) * sizeof(double)));
  PetscCall(VecRestoreArray(cloth->layout.natural, &a));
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

/* Files keep every group's attributes in its object header, which HDF5 checksums, however many
   there are: past 8 HDF5 moves them to a fractal heap and a v2 B-tree, and HDF5 1.10 reading a
   damaged one of those aborts the reader (free(): invalid pointer) instead of failing */
hid_t ClothH5FileCreation(void)
{
  hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);

  H5Pset_attr_phase_change(fcpl, 65535, 65534);
  return fcpl;
}
