/* Scene files: PETSc reads -options_file_yaml inside PetscInitialize and, when the YAML is broken,
   says only "YAML parser loading error". Check every scene file first, so that the error names
   the file, the line and the problem. */
#include "model.h"
#include "effects/effect.h"
#include <yaml.h>
#include <errno.h>
#include <ctype.h>

static int CheckFile(const char *path)
{
  FILE         *fp = fopen(path, "rb");
  yaml_parser_t parser;
  yaml_event_t  event;
  int           ok = 1, done = 0;

  if (!fp) {
    fprintf(stderr, "hycloth: -options_file_yaml %s: cannot open the scene file: %s\n", path, strerror(errno));
    return 1;
  }
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_file(&parser, fp);
  while (ok && !done) {
    ok = yaml_parser_parse(&parser, &event);
    if (ok) {
      done = event.type == YAML_STREAM_END_EVENT;
      yaml_event_delete(&event);
    }
  }
  if (!ok)
    fprintf(stderr, "hycloth: -options_file_yaml %s: not valid YAML: %s at line %lu, column %lu\n", path, parser.problem ? parser.problem : "parse error",
            (unsigned long)parser.problem_mark.line + 1, (unsigned long)parser.problem_mark.column + 1);
  yaml_parser_delete(&parser);
  fclose(fp);
  return !ok;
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

/* Check one scene file's hc_ keys once the cloth has read its options: an unknown key is an error
   (with the nearest known option as a hint), and so is a known one the scene never used (an
   effect's option without the effect, a mesh option without a mesh). Flat files only: keys of
   nested mappings are left to the unused-option warning. */
static PetscErrorCode CheckKeys(MPI_Comm comm, const char *path)
{
  FILE         *fp = fopen(path, "rb");
  yaml_parser_t parser;
  yaml_event_t  event;
  int           depth = 0, expect_key = 0, done = 0;

  PetscFunctionBegin;
  PetscCheck(fp, comm, PETSC_ERR_FILE_OPEN, "-options_file_yaml %s: cannot open the scene file", path);
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_file(&parser, fp);
  while (!done && yaml_parser_parse(&parser, &event)) {
    switch (event.type) {
    case YAML_MAPPING_START_EVENT:
      depth++;
      expect_key = 1;
      break;
    case YAML_MAPPING_END_EVENT:
      depth--;
      expect_key = depth == 1;
      break;
    case YAML_SEQUENCE_START_EVENT: depth++; break;
    case YAML_SEQUENCE_END_EVENT:
      depth--;
      expect_key = depth == 1;
      break;
    case YAML_SCALAR_EVENT:
      if (depth == 1 && expect_key) {
        const char *key = (const char *)event.data.scalar.value;
        PetscBool   used;

        if (!strncmp(key, "hc_", 3)) {
          if (!Known(key)) {
            const char *best = NULL;
            size_t      d    = (size_t)-1;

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
            if (best && d <= 3)
              SETERRQ(comm, PETSC_ERR_USER_INPUT, "-options_file_yaml %s, line %lu: unknown key '%s'; did you mean '%s'?", path,
                      (unsigned long)event.start_mark.line + 1, key, best);
            SETERRQ(comm, PETSC_ERR_USER_INPUT, "-options_file_yaml %s, line %lu: unknown key '%s' (the options are listed by -help and in docs/options.md)",
                    path, (unsigned long)event.start_mark.line + 1, key);
          }
          PetscCall(PetscOptionsUsed(NULL, key, &used)); /* the database keeps names without the dash */
          PetscCheck(used, comm, PETSC_ERR_USER_INPUT,
                     "-options_file_yaml %s, line %lu: key '%s' is not used by this scene (an option of an effect missing from hc_effects, or of a mesh it does not have?)",
                     path, (unsigned long)event.start_mark.line + 1, key);
        }
        expect_key = 0;
      } else if (depth == 1) expect_key = 1;
      break;
    case YAML_STREAM_END_EVENT: done = 1; break;
    default: break;
    }
    yaml_event_delete(&event);
  }
  yaml_parser_delete(&parser);
  fclose(fp);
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
