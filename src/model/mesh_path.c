/* Where -hc_mesh's file is: a scene file names its mesh as it lies next to it (meshes/x.yaml says
   `hc_mesh: x.msh`), so that the scene runs from any directory. A relative path that names no
   file in the working directory is looked for next to each -options_file_yaml file of the
   command line, in order; the first that exists is the mesh, and -hc_mesh becomes that path (so
   that messages and the run's check of its own files name the file read). Rank 0 looks, every
   rank hears. */
#include "model.h"
#include <unistd.h>

/* Whether a regular file or anything else is at path (a directory or a FIFO is left for the reader to refuse) */
static PetscBool Exists(const char path[])
{
  return (PetscBool)!access(path, F_OK);
}

/* The first existing dir(scene)/path of the command line's scene files into found (empty: none) */
static PetscErrorCode NextToScenes(const char path[], char found[], size_t len)
{
  int    argc;
  char **args;

  PetscFunctionBegin;
  found[0] = 0;
  PetscCall(PetscGetArgs(&argc, &args));
  for (int i = 1; i + 1 < argc && !found[0]; i++) {
    const char *scene = args[i + 1], *slash = strrchr(scene, '/');

    if (strcmp(args[i], "-options_file_yaml") || !slash) continue; /* a scene in the working directory was looked at already */
    PetscCall(PetscSNPrintf(found, len, "%.*s/%s", (int)(slash - scene), scene, path));
    if (!Exists(found)) found[0] = 0;
  }
  PetscFunctionReturn(0);
}

/* Collective: path (a buffer of len) becomes the file -hc_mesh names, where it exists */
PetscErrorCode ClothMeshFindFile(Cloth cloth, char path[], size_t len)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  PetscMPIInt rank;
  char        found[PETSC_MAX_PATH_LEN];
  int         n = 0;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  found[0] = 0;
  if (!rank && path[0] != '/' && !Exists(path)) PetscCall(NextToScenes(path, found, sizeof(found)));
  n = (int)strlen(found);
  PetscCallMPI(MPI_Bcast(&n, 1, MPI_INT, 0, comm));
  PetscCallMPI(MPI_Bcast(found, n + 1, MPI_CHAR, 0, comm));
  if (n && (size_t)n < len) PetscCall(PetscStrncpy(path, found, len));
  PetscFunctionReturn(0);
}
