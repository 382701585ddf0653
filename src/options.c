/* One place per option kind: each helper reads an option between PetscOptionsBegin/End (so -help
   documents it), checks it, and records its key. The recorded keys are what the scene-file check
   (model/scene.c) knows: the list is what the object read, never typed by hand. */
#include "clothimpl.h"

#define CLOTH_MAX_KEYS 256

static char    *keys[CLOTH_MAX_KEYS];
static PetscInt nkeys;

/* The first bad value read between PetscOptionsBegin and End: an error raised there would skip
   PetscOptionsEnd and leak what Begin allocated, so it is raised by ClothOptionsCheck after End */
static char      pending[1024];
static PetscBool has_pending;

/* Inside PetscOptionsBegin/End: note the message if !ok (the first one only) */
PetscErrorCode ClothOptionsRequire(PetscBool ok, const char format[], ...)
{
  va_list Argp;
  size_t  len;

  PetscFunctionBegin;
  if (ok || has_pending) PetscFunctionReturn(0);
  va_start(Argp, format);
  PetscCall(PetscVSNPrintf(pending, sizeof(pending), format, &len, Argp));
  va_end(Argp);
  has_pending = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* After PetscOptionsEnd: the noted error, naming the option and the value */
PetscErrorCode ClothOptionsCheck(MPI_Comm comm)
{
  PetscFunctionBegin;
  if (!has_pending) PetscFunctionReturn(0);
  has_pending = PETSC_FALSE;
  SETERRQ(comm, PETSC_ERR_USER_INPUT, "%s", pending);
}

static PetscErrorCode FreeKeys(void)
{
  PetscFunctionBegin;
  for (PetscInt k = 0; k < nkeys; k++) PetscCall(PetscFree(keys[k]));
  nkeys = 0;
  PetscFunctionReturn(0);
}

/* `name` with its dash, or a key without: stored without the dash, once */
PetscErrorCode ClothOptionsRecordKey(const char name[])
{
  const char *key = name[0] == '-' ? name + 1 : name;
  PetscBool   same;

  PetscFunctionBegin;
  for (PetscInt k = 0; k < nkeys; k++) {
    PetscCall(PetscStrcmp(keys[k], key, &same));
    if (same) PetscFunctionReturn(0);
  }
  PetscCheck(nkeys < CLOTH_MAX_KEYS, PETSC_COMM_SELF, PETSC_ERR_PLIB, "More than %d options", CLOTH_MAX_KEYS);
  if (!nkeys) PetscCall(PetscRegisterFinalize(FreeKeys));
  PetscCall(PetscStrallocpy(key, &keys[nkeys++]));
  PetscFunctionReturn(0);
}

/* Every key recorded so far in this process, without the dash */
PetscErrorCode ClothOptionsKnownKeys(PetscInt *n, const char *const **known)
{
  PetscFunctionBegin;
  *n     = nkeys;
  *known = (const char *const *)keys;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsReal(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char opt[], const char help[], ClothRange range, PetscReal *value,
                                PetscBool *set)
{
  PetscBool flg;

  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsReal(opt, help, "", *value, value, &flg));
  if (set) *set = flg;
  switch (range) {
  case CLOTH_ANY: PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(*value)), "%s must be finite, not %g", opt, (double)*value)); break;
  case CLOTH_POSITIVE:
  case CLOTH_NONNEGATIVE:
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(*value) && (*value > 0 || (range == CLOTH_NONNEGATIVE && *value == 0))),
                                  "%s must be a %s number, not %g", opt, range == CLOTH_NONNEGATIVE ? "finite non-negative" : "finite positive",
                                  (double)*value));
    break;
  case CLOTH_UNCHECKED: break;
  }
  PetscFunctionReturn(0);
}

/* An integer of at least `min` */
PetscErrorCode ClothOptionsInt(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char opt[], const char help[], PetscInt min, PetscInt *value,
                               PetscBool *set)
{
  PetscBool flg;

  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsInt(opt, help, "", *value, value, &flg));
  if (set) *set = flg;
  PetscCall(ClothOptionsRequire((PetscBool)(*value >= min), "%s must be at least %" PetscInt_FMT ", not %" PetscInt_FMT, opt, min, *value));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsBool(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], PetscBool *value, PetscBool *set)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsBool(opt, help, "", *value, value, set));
  PetscFunctionReturn(0);
}

/* One of n names; *value is the index of the chosen one */
PetscErrorCode ClothOptionsEList(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], const char *const *names, PetscInt n,
                                 PetscInt *value, PetscBool *set)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsEList(opt, help, "", names, n, names[*value], value, set));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsString(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], char value[], size_t len, PetscBool *set)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsString(opt, help, "", value, value, len, set));
  PetscFunctionReturn(0);
}

/* A 3-vector given as a,b,c: exactly 3 values, each finite; `names` says what they are ("x,y,z") */
PetscErrorCode ClothOptionsVec3(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char opt[], const char help[], const char names[],
                                PetscReal value[3], PetscBool *set)
{
  PetscInt  n = 3;
  PetscBool flg;

  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsRealArray(opt, help, "", value, &n, &flg));
  PetscCall(ClothOptionsRequire((PetscBool)(!flg || n == 3), "%s takes 3 values %s, not %" PetscInt_FMT, opt, names, n));
  for (PetscInt c = 0; c < 3; c++)
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(value[c])), "%s: component %" PetscInt_FMT " is not finite", opt, c));
  if (set) *set = flg;
  PetscFunctionReturn(0);
}

/* *n: the room in value on entry, the count given on exit */
PetscErrorCode ClothOptionsIntArray(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], PetscInt value[], PetscInt *n, PetscBool *set)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsIntArray(opt, help, "", value, n, set));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsRealArray(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], PetscReal value[], PetscInt *n, PetscBool *set)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsRealArray(opt, help, "", value, n, set));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsStringArray(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], char *value[], PetscInt *n, PetscBool *set)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(PetscOptionsStringArray(opt, help, "", value, n, set));
  PetscFunctionReturn(0);
}
