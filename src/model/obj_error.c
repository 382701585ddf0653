/* The OBJ reader's errors: each rank keeps the first it met (by key: a line of the file, or the
   order a check goes through its items in), and at the end of a phase every rank raises the one
   with the smallest key of all, so that a bad file gets the message a whole-file reader would
   give, whichever rank's chunk holds the line */
#include "obj_file.h"
#include <stdarg.h>
#include <stdint.h>

/* Record an error at key (k1, k2) unless this rank already has one at a smaller key */
PetscErrorCode ObjFail(ObjFile *obj, PetscInt64 k1, PetscInt64 k2, PetscErrorCode code, const char format[], ...)
{
  va_list args;
  size_t  used;

  PetscFunctionBegin;
  if (ObjFailed(obj) && (obj->error.key[0] < k1 || (obj->error.key[0] == k1 && obj->error.key[1] <= k2))) PetscFunctionReturn(0);
  obj->error.key[0] = k1;
  obj->error.key[1] = k2;
  obj->error.code   = code;
  va_start(args, format);
  PetscCall(PetscVSNPrintf(obj->error.message, sizeof(obj->error.message), format, &used, args));
  va_end(args);
  PetscFunctionReturn(0);
}

/* Collective: nothing if no rank failed; else every rank raises the first error of all ranks */
PetscErrorCode ObjRaise(ObjFile *obj)
{
  PetscInt64  mine[2] = {INT64_MAX, INT64_MAX}, first[2];
  PetscMPIInt owner, candidate;
  int         code;

  PetscFunctionBegin;
  if (ObjFailed(obj)) {
    mine[0] = obj->error.key[0];
    mine[1] = obj->error.key[1];
  }
  PetscCallMPI(MPIU_Allreduce(&mine[0], &first[0], 1, MPIU_INT64, MPI_MIN, obj->comm));
  if (first[0] == INT64_MAX) PetscFunctionReturn(0);
  if (mine[0] != first[0]) mine[1] = INT64_MAX;
  PetscCallMPI(MPIU_Allreduce(&mine[1], &first[1], 1, MPIU_INT64, MPI_MIN, obj->comm));
  candidate = mine[0] == first[0] && mine[1] == first[1] ? obj->rank : PETSC_MPI_INT_MAX;
  PetscCallMPI(MPIU_Allreduce(&candidate, &owner, 1, MPI_INT, MPI_MIN, obj->comm));
  code = (int)obj->error.code;
  PetscCallMPI(MPI_Bcast(&code, 1, MPI_INT, owner, obj->comm));
  PetscCallMPI(MPI_Bcast(obj->error.message, sizeof(obj->error.message), MPI_CHAR, owner, obj->comm));
  SETERRQ(obj->comm, (PetscErrorCode)code, "%s", obj->error.message);
}
