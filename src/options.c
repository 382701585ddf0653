/* One place per option kind: each helper reads an option between PetscOptionsBegin/End (so -help
   documents it), checks it, and records its key and the value the run uses. The recorded keys are
   what the scene-file check (model/scene.c) knows, and the recorded values are what a checkpoint
   compares on restart (io/checkpoint.c): both lists are what the object read, never typed by hand.

   Each helper first looks at the option's text as given, before PETSc parses it: PETSc 3.18 takes
   a bare list option as its first choice, keeps the default of a bare number, wraps integers at
   2^32 and names neither the option nor the file when a value does not parse. Here every one of
   those is an error naming the option, the value as given and, for a scene file, the file and line. */
#include "clothimpl.h"
#include <errno.h>

#define CLOTH_MAX_KEYS 256

static char    *keys[CLOTH_MAX_KEYS];
static char    *values[CLOTH_MAX_KEYS]; /* the value the last set-up used, NULL when not read */
static PetscInt nkeys;

/* Where a scene file gave a key: recorded by the scene check before PetscInitialize (model/scene.c),
   so plain static storage; an origin is named only while the database holds the value the file gave */
#define CLOTH_MAX_ORIGINS 256
static struct {
  char key[64], value[256], where[PETSC_MAX_PATH_LEN + 32];
} origins[CLOTH_MAX_ORIGINS];
static int norigins;

/* The first bad value read between PetscOptionsBegin and End: an error raised there would skip
   PetscOptionsEnd and leak what Begin allocated, so it is raised by ClothOptionsCheck after End */
static char      pending[1024];
static PetscBool has_pending;
/* the options prefix of the block being read (Given): a noted error names it, for a cloth with a
   prefix (ClothSetOptionsPrefix) is given -PREFIXhc_nx, not the -hc_nx the messages name */
static char      reading_prefix[256];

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
  if (reading_prefix[0]) PetscCall(PetscSNPrintf(pending + strlen(pending), sizeof(pending) - strlen(pending), " (options prefix %s)", reading_prefix));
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
  for (PetscInt k = 0; k < nkeys; k++) {
    PetscCall(PetscFree(keys[k]));
    PetscCall(PetscFree(values[k]));
  }
  nkeys = 0;
  PetscFunctionReturn(0);
}

static PetscErrorCode FindKey(const char name[], PetscInt *index)
{
  const char *key = name[0] == '-' ? name + 1 : name;
  PetscBool   same;

  PetscFunctionBegin;
  *index = -1;
  for (PetscInt k = 0; k < nkeys && *index < 0; k++) {
    PetscCall(PetscStrcmp(keys[k], key, &same));
    if (same) *index = k;
  }
  PetscFunctionReturn(0);
}

/* `name` with its dash, or a key without: stored without the dash, once */
PetscErrorCode ClothOptionsRecordKey(const char name[])
{
  PetscInt k;

  PetscFunctionBegin;
  PetscCall(FindKey(name, &k));
  if (k >= 0) PetscFunctionReturn(0);
  PetscCheck(nkeys < CLOTH_MAX_KEYS, PETSC_COMM_SELF, PETSC_ERR_PLIB, "More than %d options", CLOTH_MAX_KEYS);
  if (!nkeys) PetscCall(PetscRegisterFinalize(FreeKeys));
  PetscCall(PetscStrallocpy(name[0] == '-' ? name + 1 : name, &keys[nkeys]));
  values[nkeys++] = NULL;
  PetscFunctionReturn(0);
}

/* The value this set-up uses for `name` (recorded, so a restart can compare it) */
static PetscErrorCode RecordValue(const char name[], const char text[])
{
  PetscInt k;

  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(name));
  PetscCall(FindKey(name, &k));
  PetscCall(PetscFree(values[k]));
  PetscCall(PetscStrallocpy(text, &values[k]));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsRecordValue(const char name[], const char format[], ...)
{
  char    text[1024];
  va_list Argp;
  size_t  len;

  PetscFunctionBegin;
  va_start(Argp, format);
  PetscCall(PetscVSNPrintf(text, sizeof(text), format, &len, Argp));
  va_end(Argp);
  PetscCall(RecordValue(name, text));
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

/* Forget the values (not the keys): called when a set-up starts reading its options */
PetscErrorCode ClothOptionsForgetValues(void)
{
  PetscFunctionBegin;
  for (PetscInt k = 0; k < nkeys; k++) PetscCall(PetscFree(values[k]));
  PetscFunctionReturn(0);
}

/* The recorded values as "key value" lines, sorted by key (the caller frees *text) */
PetscErrorCode ClothOptionsValues(char **text)
{
  PetscInt order[CLOTH_MAX_KEYS], n = 0;
  size_t   len = 1, at = 0;

  PetscFunctionBegin;
  for (PetscInt k = 0; k < nkeys; k++) {
    if (!values[k]) continue;
    order[n++] = k;
    len += strlen(keys[k]) + strlen(values[k]) + 2;
  }
  for (PetscInt i = 1; i < n; i++) /* insertion sort: at most a few hundred keys, once a run */
    for (PetscInt j = i; j > 0 && strcmp(keys[order[j - 1]], keys[order[j]]) > 0; j--) {
      const PetscInt t = order[j];

      order[j]     = order[j - 1];
      order[j - 1] = t;
    }
  PetscCall(PetscMalloc1(len, text));
  for (PetscInt i = 0; i < n; i++) {
    const PetscInt k = order[i];

    at += (size_t)sprintf(*text + at, "%s %s\n", keys[k], values[k]);
  }
  (*text)[at] = 0;
  PetscFunctionReturn(0);
}

/* The table of values back to `text` ("key value" lines, as ClothOptionsValues wrote them): each
   cloth keeps the values its own ClothSetFromOptions read, and its set-up goes on from them, so two
   cloths alive at once (each reading into this one table) record their own */
PetscErrorCode ClothOptionsLoadValues(const char text[])
{
  const char *line = text;

  PetscFunctionBegin;
  PetscCall(ClothOptionsForgetValues());
  while (line && *line) {
    const char *space = strchr(line, ' '), *end = strchr(line, '\n');
    char       *copy;

    if (!end) end = line + strlen(line);
    if (space && space < end) {
      const size_t n = (size_t)(end - line);

      PetscCall(PetscMalloc1(n + 1, &copy));
      PetscCall(PetscArraycpy(copy, line, n));
      copy[n]            = 0;
      copy[space - line] = 0; /* key, then value */
      PetscCall(RecordValue(copy, copy + (space - line) + 1));
      PetscCall(PetscFree(copy));
    }
    line = *end ? end + 1 : end;
  }
  PetscFunctionReturn(0);
}

/* "-" + the cloth's options prefix + name without its dash: the option as the database holds it
   for this cloth (name itself without a prefix) */
PetscErrorCode ClothOptionsPrefixed(Cloth cloth, const char name[], char full[], size_t len)
{
  const char *prefix = ((PetscObject)cloth)->prefix;

  PetscFunctionBegin;
  PetscCall(PetscSNPrintf(full, len, "-%s%s", prefix ? prefix : "", name[0] == '-' ? name + 1 : name));
  PetscFunctionReturn(0);
}

/* Plain C, callable before PetscInitialize: forget the origins of the previous scene files */
void ClothOptionsForgetOrigins(void)
{
  norigins = 0;
}

/* Plain C, callable before PetscInitialize: `key` (no dash) was given `value` at `where` */
void ClothOptionsRecordOrigin(const char key[], const char value[], const char where[])
{
  if (norigins >= CLOTH_MAX_ORIGINS) return; /* an origin only adds to a message */
  snprintf(origins[norigins].key, sizeof(origins[norigins].key), "%s", key);
  snprintf(origins[norigins].value, sizeof(origins[norigins].value), "%s", value);
  snprintf(origins[norigins].where, sizeof(origins[norigins].where), "%s", where);
  norigins++;
}

/* " (-options_file_yaml F, line L)" when the value `raw` of option `opt` came from a scene file, else "" */
static const char *Origin(const char opt[], const char *raw)
{
  static char text[PETSC_MAX_PATH_LEN + 64];

  for (int i = norigins - 1; i >= 0; i--)
    if (!strcmp(origins[i].key, opt + 1) && !strcmp(origins[i].value, raw ? raw : "")) {
      snprintf(text, sizeof(text), " (%s)", origins[i].where);
      return text;
    }
  return "";
}

/* ---- the text as given ---- */

/* *given when the option is in the database; *raw its text, NULL for a bare -opt */
static PetscErrorCode Given(PetscOptionItems *PetscOptionsObject, const char opt[], PetscBool *given, const char **raw)
{
  PetscFunctionBegin;
  *raw = NULL;
  PetscCall(PetscStrncpy(reading_prefix, PetscOptionsObject->prefix ? PetscOptionsObject->prefix : "", sizeof(reading_prefix)));
  PetscCall(PetscOptionsFindPair(PetscOptionsObject->options, PetscOptionsObject->prefix, opt, raw, given));
  PetscFunctionReturn(0);
}

/* A given option must have a value: bare, or empty, is noted as an error and *ok is false */
static PetscErrorCode RequireValue(const char opt[], PetscBool given, const char *raw, const char what[], PetscBool *ok)
{
  PetscFunctionBegin;
  *ok = (PetscBool)(!given || (raw && raw[0]));
  PetscCall(ClothOptionsRequire(*ok, "%s needs a value (%s)%s", opt, what, Origin(opt, raw)));
  PetscFunctionReturn(0);
}

/* A whole decimal integer that fits in a PetscInt */
static PetscErrorCode CheckIntText(const char opt[], const char *raw, const char *text, PetscBool *ok)
{
  char     *end;
  long long v;

  PetscFunctionBegin;
  errno = 0;
  v     = strtoll(text, &end, 10);
  *ok   = (PetscBool)(end != text && !*end);
  PetscCall(ClothOptionsRequire(*ok, "%s must be an integer, not '%s'%s", opt, text, Origin(opt, raw)));
  if (!*ok) PetscFunctionReturn(0);
  *ok = (PetscBool)(errno != ERANGE && v >= PETSC_MIN_INT && v <= PETSC_MAX_INT);
  PetscCall(ClothOptionsRequire(*ok, "%s %s is out of range: integers here are at most %" PetscInt_FMT " in size%s", opt, text, (PetscInt)PETSC_MAX_INT,
                                Origin(opt, raw)));
  PetscFunctionReturn(0);
}

/* A whole number as strtod reads it (inf and nan included: the ranges are checked after) */
static PetscErrorCode CheckRealText(const char opt[], const char *raw, const char *text, PetscBool *ok)
{
  char *end;

  PetscFunctionBegin;
  (void)strtod(text, &end);
  *ok = (PetscBool)(end != text && !*end);
  PetscCall(ClothOptionsRequire(*ok, "%s must be a number, not '%s'%s", opt, text, Origin(opt, raw)));
  PetscFunctionReturn(0);
}

/* Each comma-separated item of raw passes check (for an integer list, an item may be a range a-b, as PETSc reads it) */
static PetscErrorCode CheckListText(const char opt[], const char *raw, PetscErrorCode (*check)(const char[], const char *, const char *, PetscBool *),
                                    PetscBool ranges, PetscBool *ok)
{
  char  copy[4096], *item, *save = NULL;
  char *dash;

  PetscFunctionBegin;
  *ok = (PetscBool)(strlen(raw) < sizeof(copy));
  PetscCall(ClothOptionsRequire(*ok, "%s: the list is too long (%zu characters)%s", opt, strlen(raw), Origin(opt, raw)));
  if (!*ok) PetscFunctionReturn(0);
  PetscCall(PetscStrncpy(copy, raw, sizeof(copy)));
  for (item = strtok_r(copy, ",", &save); item && *ok; item = strtok_r(NULL, ",", &save)) {
    dash = ranges ? strchr(item + 1, '-') : NULL;
    if (dash) {
      *dash = 0;
      PetscCall(check(opt, raw, item, ok));
      if (*ok) PetscCall(check(opt, raw, dash + 1, ok));
    } else PetscCall(check(opt, raw, item, ok));
  }
  PetscFunctionReturn(0);
}

/* The shortest text that reads back as value: what a user wrote (0.2, not 0.20000000000000001) */
static void FormatReal(PetscReal value, char text[], size_t len)
{
  for (int digits = 15; digits <= 17; digits++) {
    snprintf(text, len, "%.*g", digits, (double)value);
    if (strtod(text, NULL) == (double)value) return;
  }
}

static PetscErrorCode JoinReals(const PetscReal value[], PetscInt n, char text[], size_t len)
{
  size_t at = 0;

  PetscFunctionBegin;
  text[0] = 0;
  for (PetscInt i = 0; i < n && at < len; i++) {
    char one[32];

    FormatReal(value[i], one, sizeof(one));
    at += (size_t)snprintf(text + at, len - at, "%s%s", i ? "," : "", one);
  }
  PetscFunctionReturn(0);
}

/* The start of every helper but the flags': the key recorded, and the option's text as given, which
   must not be empty when the option is given (*ok false, the error noted, when it is) */
static PetscErrorCode ValueAsGiven(PetscOptionItems *PetscOptionsObject, const char opt[], const char what[], PetscBool *given, const char **raw, PetscBool *ok)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(Given(PetscOptionsObject, opt, given, raw));
  PetscCall(RequireValue(opt, *given, *raw, what, ok));
  PetscFunctionReturn(0);
}

/* ---- the helpers ---- */

PetscErrorCode ClothOptionsReal(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char opt[], const char help[], ClothRange range, PetscReal *value,
                                PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;
  char        text[32];

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "a number", &given, &raw, &ok));
  if (ok && given) PetscCall(CheckRealText(opt, raw, raw, &ok));
  if (ok) PetscCall(PetscOptionsReal(opt, help, "", *value, value, &flg));
  if (set) *set = flg;
  switch (range) {
  case CLOTH_ANY:
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(*value)), "%s must be finite, not %g%s", opt, (double)*value, Origin(opt, raw)));
    break;
  case CLOTH_POSITIVE:
  case CLOTH_NONNEGATIVE:
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(*value) && (*value > 0 || (range == CLOTH_NONNEGATIVE && *value == 0))),
                                  "%s must be a %s number, not %g%s", opt, range == CLOTH_NONNEGATIVE ? "finite non-negative" : "finite positive",
                                  (double)*value, Origin(opt, raw)));
    break;
  case CLOTH_UNCHECKED: break;
  }
  PetscCall(JoinReals(value, 1, text, sizeof(text)));
  PetscCall(RecordValue(opt, text));
  PetscFunctionReturn(0);
}

/* An integer of at least `min` */
PetscErrorCode ClothOptionsInt(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char opt[], const char help[], PetscInt min, PetscInt *value,
                               PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "an integer", &given, &raw, &ok));
  if (ok && given) PetscCall(CheckIntText(opt, raw, raw, &ok));
  if (ok) PetscCall(PetscOptionsInt(opt, help, "", *value, value, &flg));
  if (set) *set = flg;
  PetscCall(
    ClothOptionsRequire((PetscBool)(*value >= min), "%s must be at least %" PetscInt_FMT ", not %" PetscInt_FMT "%s", opt, min, *value, Origin(opt, raw)));
  PetscCall(ClothOptionsRecordValue(opt, "%" PetscInt_FMT, *value));
  PetscFunctionReturn(0);
}

/* A bare -opt is true, as in PETSc; else one of PETSc's words for true and false */
PetscErrorCode ClothOptionsBool(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], PetscBool *value, PetscBool *set)
{
  static const char *const words[] = {"true", "false", "yes", "no", "on", "off", "1", "0"};
  PetscBool                given, ok = PETSC_TRUE, same, flg = PETSC_FALSE;
  const char              *raw;

  PetscFunctionBegin;
  PetscCall(ClothOptionsRecordKey(opt));
  PetscCall(Given(PetscOptionsObject, opt, &given, &raw));
  if (given && raw && raw[0]) {
    ok = PETSC_FALSE;
    for (size_t w = 0; w < PETSC_STATIC_ARRAY_LENGTH(words) && !ok; w++) {
      PetscCall(PetscStrcasecmp(raw, words[w], &same));
      ok = same;
    }
    PetscCall(ClothOptionsRequire(ok, "%s takes true or false (yes or no, on or off, 1 or 0, or nothing for true), not '%s'%s", opt, raw, Origin(opt, raw)));
  }
  if (ok) PetscCall(PetscOptionsBool(opt, help, "", *value, value, &flg));
  if (set) *set = flg;
  PetscCall(RecordValue(opt, *value ? "true" : "false"));
  PetscFunctionReturn(0);
}

/* Is raw one of the n names (as PETSc compares them: without case for a list, with it for a type)? If not, note the error listing them */
static PetscErrorCode RequireName(const char opt[], const char *raw, const char *const *names, PetscInt n, PetscBool nocase, PetscBool *ok)
{
  char      list[1024];
  size_t    at = 0;
  PetscBool same;

  PetscFunctionBegin;
  *ok = PETSC_FALSE;
  for (PetscInt i = 0; i < n && !*ok; i++) {
    if (!names[i]) continue;
    if (nocase) PetscCall(PetscStrcasecmp(raw, names[i], &same));
    else PetscCall(PetscStrcmp(raw, names[i], &same));
    *ok = same;
  }
  if (*ok) PetscFunctionReturn(0);
  list[0] = 0;
  for (PetscInt i = 0; i < n && at < sizeof(list); i++)
    if (names[i]) at += (size_t)snprintf(list + at, sizeof(list) - at, "%s%s", at ? ", " : "", names[i]);
  PetscCall(ClothOptionsRequire(PETSC_FALSE, "%s must be one of %s; not '%s'%s", opt, list, raw, Origin(opt, raw)));
  PetscFunctionReturn(0);
}

/* One of n names; *value is the index of the chosen one */
PetscErrorCode ClothOptionsEList(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], const char *const *names, PetscInt n,
                                 PetscInt *value, PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "a name", &given, &raw, &ok));
  if (ok && given) PetscCall(RequireName(opt, raw, names, n, PETSC_TRUE, &ok));
  if (ok) PetscCall(PetscOptionsEList(opt, help, "", names, n, names[*value], value, &flg));
  if (set) *set = flg;
  PetscCall(RecordValue(opt, names[*value]));
  PetscFunctionReturn(0);
}

/* One name of a PETSc function list (a type); value holds the default on entry */
PetscErrorCode ClothOptionsFList(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], const char man[], PetscFunctionList list,
                                 char value[], size_t len, PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw, **names;
  int         n;

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "a name", &given, &raw, &ok));
  if (ok && given) {
    PetscCall(PetscFunctionListGet(list, &names, &n));
    PetscCall(RequireName(opt, raw, names, n, PETSC_FALSE, &ok));
    PetscCall(PetscFree(names));
  }
  if (ok) PetscCall(PetscOptionsFList(opt, help, man, list, value, value, len, &flg));
  if (set) *set = flg;
  if (value[0]) PetscCall(RecordValue(opt, value));
  PetscFunctionReturn(0);
}

/* A non-empty string */
PetscErrorCode ClothOptionsString(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], char value[], size_t len, PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "a non-empty text", &given, &raw, &ok));
  if (ok) PetscCall(PetscOptionsString(opt, help, "", value, value, len, &flg));
  if (set) *set = flg;
  PetscCall(RecordValue(opt, value));
  PetscFunctionReturn(0);
}

/* A 3-vector given as a,b,c: exactly 3 values, each finite; `names` says what they are ("x,y,z") */
PetscErrorCode ClothOptionsVec3(PetscOptionItems *PetscOptionsObject, MPI_Comm comm, const char opt[], const char help[], const char names[],
                                PetscReal value[3], PetscBool *set)
{
  PetscInt    n = 3;
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;
  char        text[256];

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, names, &given, &raw, &ok));
  if (ok && given) PetscCall(CheckListText(opt, raw, CheckRealText, PETSC_FALSE, &ok));
  if (ok) PetscCall(PetscOptionsRealArray(opt, help, "", value, &n, &flg));
  PetscCall(ClothOptionsRequire((PetscBool)(!flg || n == 3), "%s takes 3 values %s, not %" PetscInt_FMT "%s", opt, names, n, Origin(opt, raw)));
  for (PetscInt c = 0; c < 3; c++)
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(value[c])), "%s: component %" PetscInt_FMT " is not finite%s", opt, c, Origin(opt, raw)));
  if (set) *set = flg;
  PetscCall(JoinReals(value, 3, text, sizeof(text)));
  PetscCall(RecordValue(opt, text));
  PetscFunctionReturn(0);
}

/* *n: the room in value on entry, the count given on exit */
PetscErrorCode ClothOptionsIntArray(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], PetscInt value[], PetscInt *n, PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;
  char        text[4096];
  size_t      at = 0;

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "comma-separated integers", &given, &raw, &ok));
  if (ok && given) PetscCall(CheckListText(opt, raw, CheckIntText, PETSC_TRUE, &ok));
  if (ok) PetscCall(PetscOptionsIntArray(opt, help, "", value, n, &flg));
  else *n = 0;
  if (set) *set = flg;
  if (!flg) PetscFunctionReturn(0); /* no default to record */
  text[0] = 0;
  for (PetscInt i = 0; i < *n && at < sizeof(text); i++) at += (size_t)snprintf(text + at, sizeof(text) - at, "%s%" PetscInt_FMT, i ? "," : "", value[i]);
  PetscCall(RecordValue(opt, text));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsRealArray(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], PetscReal value[], PetscInt *n, PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;
  char        text[4096];

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "comma-separated numbers", &given, &raw, &ok));
  if (ok && given) PetscCall(CheckListText(opt, raw, CheckRealText, PETSC_FALSE, &ok));
  if (ok) PetscCall(PetscOptionsRealArray(opt, help, "", value, n, &flg));
  else *n = 0;
  if (set) *set = flg;
  if (!flg) PetscFunctionReturn(0);
  PetscCall(JoinReals(value, *n, text, sizeof(text)));
  PetscCall(RecordValue(opt, text));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOptionsStringArray(PetscOptionItems *PetscOptionsObject, const char opt[], const char help[], char *value[], PetscInt *n, PetscBool *set)
{
  PetscBool   given, ok, flg = PETSC_FALSE;
  const char *raw;

  PetscFunctionBegin;
  PetscCall(ValueAsGiven(PetscOptionsObject, opt, "comma-separated names", &given, &raw, &ok));
  if (ok) PetscCall(PetscOptionsStringArray(opt, help, "", value, n, &flg));
  else *n = 0;
  if (set) *set = flg;
  if (flg) PetscCall(RecordValue(opt, raw));
  PetscFunctionReturn(0);
}
