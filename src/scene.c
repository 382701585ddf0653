/* Scene files: PETSc reads -options_file_yaml inside PetscInitialize and, when the YAML is broken,
   says only "YAML parser loading error". Check every scene file first, so that the error names
   the file, the line and the problem. */
#include <hycloth.h>
#include <yaml.h>
#include <errno.h>

static int CheckFile(const char *path)
{
  FILE        *fp = fopen(path, "rb");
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
  if (!ok) fprintf(stderr, "hycloth: -options_file_yaml %s: not valid YAML: %s at line %lu, column %lu\n", path, parser.problem ? parser.problem : "parse error", (unsigned long)parser.problem_mark.line + 1, (unsigned long)parser.problem_mark.column + 1);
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
