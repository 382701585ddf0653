/* Scene files: PETSc reads -options_file_yaml inside PetscInitialize and, when the YAML is broken,
   says only "YAML parser loading error". Check every scene file first, so that the error names
   the file, the line and the problem. */
#include <hycloth.h>
#include <yaml.h>
#include <errno.h>
#include <stdlib.h>

/* Before MPI is up: print on the first rank only (Open MPI's launcher sets this variable) */
static int FirstRank(void)
{
  const char *r = getenv("OMPI_COMM_WORLD_RANK");
  return !r || !strcmp(r, "0");
}

static int CheckFile(const char *path)
{
  FILE        *fp = fopen(path, "rb");
  yaml_parser_t parser;
  yaml_event_t  event;
  int           ok = 1, done = 0;

  if (!fp) {
    if (FirstRank()) fprintf(stderr, "hycloth: -options_file_yaml %s: cannot open the scene file: %s\n", path, strerror(errno));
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
  if (!ok && FirstRank()) fprintf(stderr, "hycloth: -options_file_yaml %s: not valid YAML: %s at line %lu, column %lu\n", path, parser.problem ? parser.problem : "parse error", (unsigned long)parser.problem_mark.line + 1, (unsigned long)parser.problem_mark.column + 1);
  yaml_parser_delete(&parser);
  fclose(fp);
  return !ok;
}

/*@C
  ClothCheckSceneFiles - checks that every -options_file_yaml file in the arguments opens and is
  valid YAML; call it before PetscInitialize. Returns 0 when all are, 1 (after printing why) when not.
@*/
int ClothCheckSceneFiles(int argc, char **argv)
{
  int bad = 0;

  for (int i = 1; i < argc; i++)
    if (!strcmp(argv[i], "-options_file_yaml")) {
      if (i + 1 >= argc) {
        if (FirstRank()) fprintf(stderr, "hycloth: -options_file_yaml needs a file name\n");
        return 1;
      }
      bad |= CheckFile(argv[++i]);
    }
  return bad;
}
