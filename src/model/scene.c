/* Scene files: PETSc reads -options_file_yaml inside PetscInitialize and, when the YAML is broken,
   says only "YAML parser loading error". Check every scene file first, so that the error names
   the file, the line and the problem. */
#include "model.h"
#include "effects/effect.h"
#include <yaml.h>
#include <errno.h>
#include <ctype.h>

/* Plain C: these run before PetscInitialize (PETSc reads the scene files inside it) */

/* The top-level keys seen so far in one file, for duplicates */
typedef struct {
  char         **key;
  unsigned long *line;
  size_t         n, room;
} SeenKeys;

static int Seen(SeenKeys *seen, const char *key, unsigned long line, unsigned long *first)
{
  for (size_t i = 0; i < seen->n; i++)
    if (!strcmp(seen->key[i], key)) {
      *first = seen->line[i];
      return 1;
    }
  if (seen->n == seen->room) {
    size_t         room = seen->room ? 2 * seen->room : 64;
    char         **key2 = realloc(seen->key, room * sizeof(char *));
    unsigned long *line2;

    if (!key2) return 0;
    seen->key = key2;
    line2     = realloc(seen->line, room * sizeof(unsigned long));
    if (!line2) return 0;
    seen->line = line2;
    seen->room = room;
  }
  seen->key[seen->n]  = strdup(key);
  seen->line[seen->n] = line;
  if (seen->key[seen->n]) seen->n++;
  return 0;
}

static void SeenFree(SeenKeys *seen)
{
  for (size_t i = 0; i < seen->n; i++) free(seen->key[i]);
  free(seen->key);
  free(seen->line);
}

/* What PETSc's YAML reader would take silently or refuse without saying where, refused here with
   the file and line: a scene that is not one mapping of options, a key given twice (PETSc keeps
   the last), a key that is not a name, an hc_ key holding a mapping (PETSc would read it as
   options hc_KEY_..., which are not the option the key names). The values of hc_ keys are recorded
   with their line, so that a value the option helpers refuse names where it was given. */
static int CheckStructure(const char *path, yaml_parser_t *parser, char *why, size_t len)
{
  yaml_event_t  event;
  SeenKeys      seen  = {NULL, NULL, 0, 0};
  int           depth = 0, documents = 0, expect_key = 0, done = 0, bad = 0;
  char          key[256] = "", value[1024] = "";
  unsigned long line = 0, key_line = 0, first;
  int           in_value_list = 0;

  while (!bad && !done) {
    if (!yaml_parser_parse(parser, &event)) {
      snprintf(why, len, "not valid YAML: %s at line %lu, column %lu", parser->problem ? parser->problem : "parse error",
               (unsigned long)parser->problem_mark.line + 1, (unsigned long)parser->problem_mark.column + 1);
      bad = 1;
      break;
    }
    line = (unsigned long)event.start_mark.line + 1;
    switch (event.type) {
    case YAML_STREAM_END_EVENT: done = 1; break;
    case YAML_DOCUMENT_START_EVENT:
      if (++documents > 1) {
        snprintf(why, len, "line %lu: a second YAML document; a scene is one mapping of options", line);
        bad = 1;
      }
      break;
    case YAML_SCALAR_EVENT:
      if (depth == 0) {
        snprintf(why, len, "line %lu: the scene is a single value; a scene is a mapping of options (key: value, one per line)", line);
        bad = 1;
      } else if (depth == 1 && expect_key) {
        snprintf(key, sizeof(key), "%s", (const char *)event.data.scalar.value);
        key_line = line;
        if (Seen(&seen, key, line, &first)) {
          snprintf(why, len, "line %lu: key '%s' is given twice (first at line %lu)", line, key, first);
          bad = 1;
        }
        expect_key = 0;
      } else if (depth == 1) {
        if (!strncmp(key, "hc_", 3)) {
          char where[PETSC_MAX_PATH_LEN + 32];

          snprintf(where, sizeof(where), "-options_file_yaml %s, line %lu", path, line);
          ClothOptionsRecordOrigin(key, (const char *)event.data.scalar.value, where);
        }
        expect_key = 1;
      } else if (depth == 2 && in_value_list) {
        size_t at = strlen(value);

        snprintf(value + at, sizeof(value) - at, "%s%s", at ? "," : "", (const char *)event.data.scalar.value);
      }
      break;
    case YAML_ALIAS_EVENT:
      if (depth == 1) {
        if (expect_key) {
          snprintf(why, len, "line %lu: a key must be a name, not an alias", line);
          bad = 1;
        }
        expect_key = !expect_key;
      }
      break;
    case YAML_SEQUENCE_START_EVENT:
    case YAML_MAPPING_START_EVENT:
      if (depth == 0 && event.type == YAML_SEQUENCE_START_EVENT) {
        snprintf(why, len, "line %lu: the scene is a list; a scene is a mapping of options (key: value, one per line)", line);
        bad = 1;
      } else if (depth == 1 && expect_key) {
        snprintf(why, len, "line %lu: a key must be a name, not a %s", line, event.type == YAML_SEQUENCE_START_EVENT ? "list" : "mapping");
        bad = 1;
      } else if (depth == 1 && event.type == YAML_MAPPING_START_EVENT && !strncmp(key, "hc_", 3)) {
        snprintf(why, len, "line %lu: key '%s' holds a mapping; it takes a value (PETSc would read the mapping as options %s_KEY, not as %s)", line, key, key,
                 key);
        bad = 1;
      } else if (depth == 1 && event.type == YAML_SEQUENCE_START_EVENT) {
        in_value_list = 1;
        value[0]      = 0;
      }
      depth++;
      if (depth == 1) expect_key = 1;
      break;
    case YAML_SEQUENCE_END_EVENT:
    case YAML_MAPPING_END_EVENT:
      depth--;
      if (depth == 1) {
        if (in_value_list && !strncmp(key, "hc_", 3)) {
          char where[PETSC_MAX_PATH_LEN + 32];

          snprintf(where, sizeof(where), "-options_file_yaml %s, line %lu", path, key_line);
          ClothOptionsRecordOrigin(key, value, where);
        }
        in_value_list = 0;
        expect_key    = 1;
      }
      break;
    default: break;
    }
    yaml_event_delete(&event);
  }
  SeenFree(&seen);
  return bad;
}

static int CheckFile(const char *path)
{
  FILE         *fp = fopen(path, "rb");
  yaml_parser_t parser;
  char          why[PETSC_MAX_PATH_LEN + 512];
  int           bad;

  if (!fp) {
    fprintf(stderr, "hycloth: -options_file_yaml %s: cannot open the scene file: %s\n", path, strerror(errno));
    return 1;
  }
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_file(&parser, fp);
  bad = CheckStructure(path, &parser, why, sizeof(why));
  if (bad) fprintf(stderr, "hycloth: -options_file_yaml %s: %s\n", path, why);
  yaml_parser_delete(&parser);
  fclose(fp);
  return bad;
}

/*@C
  ClothCheckSceneFiles - checks that every -options_file_yaml file in the arguments opens and is
  valid YAML; call it after MPI_Init and before PetscInitialize. Rank 0 reads the files and says
  what is wrong; every rank gets 0 when all are good, 1 when not.
@*/
int ClothCheckSceneFiles(MPI_Comm comm, int argc, char **argv)
{
  int bad = 0, rank;

  MPI_Comm_rank(comm, &rank);
  ClothOptionsForgetOrigins();
  for (int i = 1; !rank && i < argc; i++)
    if (!strcmp(argv[i], "-options_file_yaml")) {
      if (i + 1 >= argc) {
        fprintf(stderr, "hycloth: -options_file_yaml needs a file name\n");
        bad = 1;
        break;
      }
      bad |= CheckFile(argv[++i]);
    }
  MPI_Bcast(&bad, 1, MPI_INT, 0, comm);
  return bad;
}

/* A key the cloth knows: one its options helpers recorded (src/options.c: every option it read, or
   knows of and did not read, this run), an option of a region (hc_region<r>_...), or of a registered
   effect, hc_NAME or hc_NAME_..., which only an effect the scene names reads */
static PetscBool Known(const char *key)
{
  PetscInt           n;
  const char *const *keys;
  const char        *name;

  if (ClothOptionsKnownKeys(&n, &keys)) return PETSC_FALSE;
  for (PetscInt k = 0; k < n; k++)
    if (!strcmp(key, keys[k])) return PETSC_TRUE;
  if (!strncmp(key, "hc_region", 9) && isdigit((unsigned char)key[9])) {
    const char *rest = key + 9;

    while (isdigit((unsigned char)*rest)) rest++;
    if (*rest++ != '_') return PETSC_FALSE;
    for (PetscInt k = 0; k < n; k++)
      if (!strncmp(keys[k], "hc_region1_", 11) && !strcmp(rest, keys[k] + 11)) return PETSC_TRUE;
    /* no region was read: the suffixes of region 1 are unknown, so trust the pattern */
    for (PetscInt k = 0; k < n; k++)
      if (!strncmp(keys[k], "hc_region1_", 11)) return PETSC_FALSE;
    return PETSC_TRUE;
  }
  for (PetscInt k = 0; !ClothEffectsRegisteredName(k, &name) && name; k++) {
    const size_t len = strlen(name);

    if (!strncmp(key + 3, name, len) && (key[3 + len] == 0 || key[3 + len] == '_')) return PETSC_TRUE;
  }
  return PETSC_FALSE;
}

/* edit distance, for the hint */
static size_t Distance(const char *a, const char *b)
{
  size_t la = strlen(a), lb = strlen(b), row[128];

  if (lb >= 128) return (size_t)-1;
  for (size_t j = 0; j <= lb; j++) row[j] = j;
  for (size_t i = 1; i <= la; i++) {
    size_t diag = row[0];

    row[0] = i;
    for (size_t j = 1; j <= lb; j++) {
      const size_t up = row[j], best = PetscMin(PetscMin(row[j] + 1, row[j - 1] + 1), diag + (a[i - 1] != b[j - 1]));

      diag   = up;
      row[j] = best;
    }
  }
  return row[lb];
}

/* What is wrong with one hc_ key of a scene file once the cloth has read its options ("" when
   nothing): unknown (with the nearest known option as a hint), or known and never used (an
   effect's option without the effect, a mesh option without a mesh) */
static PetscErrorCode KeyProblem(const char *path, unsigned long line, const char *key, char problem[], size_t len)
{
  PetscBool used;

  PetscFunctionBegin;
  problem[0] = 0;
  if (strncmp(key, "hc_", 3)) PetscFunctionReturn(0);
  if (!Known(key)) {
    const char        *best = NULL;
    size_t             d    = (size_t)-1;
    PetscInt           nknown;
    const char *const *known;

    PetscCall(ClothOptionsKnownKeys(&nknown, &known));
    for (PetscInt k = 0; k < nknown; k++) {
      const size_t dk = Distance(key, known[k]);

      if (dk < d) {
        d    = dk;
        best = known[k];
      }
    }
    if (best && d <= 3) PetscCall(PetscSNPrintf(problem, len, "-options_file_yaml %s, line %lu: unknown key '%s'; did you mean '%s'?", path, line, key, best));
    else
      PetscCall(PetscSNPrintf(problem, len, "-options_file_yaml %s, line %lu: unknown key '%s' (the options are listed by -help and in docs/options.md)", path,
                              line, key));
    PetscFunctionReturn(0);
  }
  PetscCall(PetscOptionsUsed(NULL, key, &used)); /* the database keeps names without the dash */
  if (!used)
    PetscCall(
      PetscSNPrintf(problem, len,
                    "-options_file_yaml %s, line %lu: key '%s' is not used by this scene (an option of an effect missing from hc_effects, or of a mesh it does not have?)",
                    path, line, key));
  PetscFunctionReturn(0);
}

/* Check one scene file's top-level hc_ keys (its structure was checked before PetscInitialize);
   the parser is freed before any error */
static PetscErrorCode CheckKeys(MPI_Comm comm, const char *path)
{
  FILE         *fp = fopen(path, "rb");
  yaml_parser_t parser;
  yaml_event_t  event;
  int           depth = 0, expect_key = 0, done = 0;
  char          problem[PETSC_MAX_PATH_LEN + 512] = "";

  PetscFunctionBegin;
  PetscCheck(fp, comm, PETSC_ERR_FILE_OPEN, "-options_file_yaml %s: cannot open the scene file", path);
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_file(&parser, fp);
  while (!done && !problem[0] && yaml_parser_parse(&parser, &event)) {
    PetscErrorCode ierr = 0;

    switch (event.type) {
    case YAML_MAPPING_START_EVENT:
    case YAML_SEQUENCE_START_EVENT:
      depth++;
      if (depth == 1) expect_key = 1;
      break;
    case YAML_MAPPING_END_EVENT:
    case YAML_SEQUENCE_END_EVENT:
      depth--;
      if (depth == 1) expect_key = 1;
      break;
    case YAML_SCALAR_EVENT:
    case YAML_ALIAS_EVENT:
      if (depth == 1 && expect_key && event.type == YAML_SCALAR_EVENT)
        ierr = KeyProblem(path, (unsigned long)event.start_mark.line + 1, (const char *)event.data.scalar.value, problem, sizeof(problem));
      if (depth == 1) expect_key = !expect_key;
      break;
    case YAML_STREAM_END_EVENT: done = 1; break;
    default: break;
    }
    yaml_event_delete(&event);
    if (ierr) {
      yaml_parser_delete(&parser);
      fclose(fp);
      PetscCall(ierr);
    }
  }
  yaml_parser_delete(&parser);
  fclose(fp);
  PetscCheck(!problem[0], comm, PETSC_ERR_USER_INPUT, "%s", problem);
  PetscFunctionReturn(0);
}

/*@C
  ClothCheckSceneKeys - after ClothSetUp: every hc_ key of every -options_file_yaml scene in the
  arguments is a known option that the cloth used (PETSc's own keys, ksp_type and the like, are
  left to the unused-option warning after the first step)
@*/
PetscErrorCode ClothCheckSceneKeys(Cloth cloth, int argc, char **argv)
{
  PetscFunctionBegin;
  for (int i = 1; i + 1 < argc; i++)
    if (!strcmp(argv[i], "-options_file_yaml")) PetscCall(CheckKeys(PetscObjectComm((PetscObject)cloth), argv[++i]));
  PetscFunctionReturn(0);
}
