/* The run's own files against its inputs. Before the output or a checkpoint is created, every file
   the run writes (the -hc_output file, its XDMF companion and that one's temporary name, the
   -hc_checkpoint file and its temporary name) is checked on rank 0:
   - it must not be a file the run reads (-hc_mesh, the scene files of -options_file_yaml and
     -options_file, -hc_restart, PETSc's petscrc files), compared as files (device and inode,
     through hard links, symbolic links and .. paths), not as strings. The one exception is
     -hc_restart as -hc_checkpoint, the resubmission idiom: the checkpoint is read whole at set-up
     and only ever replaced by a rename;
   - no two of them may be the same file;
   - if it exists it must be a regular file. A symbolic link is refused too, wherever it points:
     the output would write through it (to its target) and the checkpoint's rename would replace
     the link itself, so neither does what a link asks for. A FIFO, a directory, a device or a
     socket is refused: the output would hang on it or fail, and a checkpoint renamed over one
     would replace the special file (as root, /dev/full by an HDF5 file).
   Every rank learns the verdict, so all stop together. */
#include "io.h"
#include <sys/stat.h>
#include <unistd.h>

typedef struct {
  const char *option; /* the option that names it */
  const char *value;  /* its value (NULL: path is the value) */
  const char *what;   /* what path is to that value: "XDMF file", "temporary file" (NULL: the file itself) */
  char        path[PETSC_MAX_PATH_LEN + 32];
} ClothPath;

#define MAX_READ  32
#define MAX_WRITE 5

/* What kind of file a non-regular one is, for the message */
static const char *Kind(mode_t mode)
{
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

/* The directory part of path ("." for none; "/x" keeps its root) */
static void Directory(const char *path, char *dir, size_t len)
{
  const char *slash = strrchr(path, '/');

  if (!slash) {
    snprintf(dir, len, ".");
    return;
  }
  snprintf(dir, len, "%.*s", (int)(slash == path ? 1 : slash - path), path);
}

/* Whether a and b are one file. Existing files are compared by device and inode (through links
   and .. paths); two that do not exist yet by their directory's device and inode and their names
   (so out.h5 and d/../out.h5 are one file before either is created). */
static PetscBool SameFile(const char *a, const char *b)
{
  struct stat sa, sb;
  const int   ea = stat(a, &sa), eb = stat(b, &sb);
  const char *na = strrchr(a, '/'), *nb = strrchr(b, '/');
  char        da[PETSC_MAX_PATH_LEN + 16], db[PETSC_MAX_PATH_LEN + 16];

  if (!ea && !eb) return (PetscBool)(sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino);
  if (!ea || !eb) return PETSC_FALSE;
  if (strcmp(na ? na + 1 : a, nb ? nb + 1 : b)) return PETSC_FALSE;
  Directory(a, da, sizeof(da));
  Directory(b, db, sizeof(db));
  if (stat(da, &sa) || stat(db, &sb)) return (PetscBool)!strcmp(a, b); /* no such directory: creating it fails anyway */
  return (PetscBool)(sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino);
}

/* "-hc_output run.h5's XDMF file run.xmf", or "-hc_mesh m.obj" */
static void Describe(const ClothPath *p, char *buf, size_t len)
{
  if (p->what) snprintf(buf, len, "%s %s's %s %s", p->option, p->value, p->what, p->path);
  else snprintf(buf, len, "%s %s", p->option, p->path);
}

static void AddPath(ClothPath *list, PetscInt *n, PetscInt max, const char *option, const char *value, const char *what, const char *path)
{
  if (*n >= max || !path || !path[0]) return;
  list[*n].option = option;
  list[*n].value  = value;
  list[*n].what   = what;
  snprintf(list[*n].path, sizeof(list[*n].path), "%s", path);
  (*n)++;
}

/* The files the run reads: its options' and PETSc's arguments' (the scene files are read inside
   PetscInitialize and leave no trace in the options database) */
static PetscErrorCode ReadFiles(Cloth cloth, ClothPath *in, PetscInt *n)
{
  int         argc;
  char      **args, *env = getenv("PETSC_OPTIONS"), *copy, *tok, *save = NULL, *prev = NULL, rc[PETSC_MAX_PATH_LEN];
  const char *home = getenv("HOME");

  PetscFunctionBegin;
  *n = 0;
  AddPath(in, n, MAX_READ, "-hc_mesh", NULL, NULL, cloth->shape.mesh_file);
  AddPath(in, n, MAX_READ, "-hc_restart", NULL, NULL, cloth->run.restart);
  PetscCall(PetscGetArgs(&argc, &args));
  for (int i = 1; i + 1 < argc; i++)
    if (!strcmp(args[i], "-options_file_yaml") || !strcmp(args[i], "-options_file")) AddPath(in, n, MAX_READ, args[i], NULL, NULL, args[i + 1]);
  if (env) {
    PetscCall(PetscStrallocpy(env, &copy));
    for (tok = strtok_r(copy, " \t\n", &save); tok; prev = tok, tok = strtok_r(NULL, " \t\n", &save)) {
      if (prev && !strcmp(prev, "-options_file_yaml")) AddPath(in, n, MAX_READ, "PETSC_OPTIONS' -options_file_yaml", NULL, NULL, tok);
      if (prev && !strcmp(prev, "-options_file")) AddPath(in, n, MAX_READ, "PETSC_OPTIONS' -options_file", NULL, NULL, tok);
    }
    PetscCall(PetscFree(copy));
  }
  /* PetscInitialize reads these when they exist */
  AddPath(in, n, MAX_READ, "PETSc's options file", NULL, NULL, ".petscrc");
  AddPath(in, n, MAX_READ, "PETSc's options file", NULL, NULL, "petscrc");
  if (home) {
    snprintf(rc, sizeof(rc), "%s/.petscrc", home);
    AddPath(in, n, MAX_READ, "PETSc's options file", NULL, NULL, rc);
  }
  PetscFunctionReturn(0);
}

/* The files the run writes, named as output.c and checkpoint.c name them */
static PetscErrorCode WrittenFiles(Cloth cloth, ClothPath *out, PetscInt *n)
{
  const char *h5 = cloth->run.output, *ck = cloth->run.checkpoint;
  char        xmf[PETSC_MAX_PATH_LEN + 16], tmp[PETSC_MAX_PATH_LEN + 32], *base, *dot;

  PetscFunctionBegin;
  *n = 0;
  if (h5[0]) {
    AddPath(out, n, MAX_WRITE, "-hc_output", NULL, NULL, h5);
    /* ClothOutputOpen: the output's name with its extension replaced by .xmf */
    snprintf(xmf, sizeof(xmf), "%s", h5);
    base = strrchr(xmf, '/');
    dot  = strrchr(base ? base : xmf, '.');
    if (dot) *dot = 0;
    PetscCall(PetscStrlcat(xmf, ".xmf", sizeof(xmf)));
    AddPath(out, n, MAX_WRITE, "-hc_output", h5, "XDMF file", xmf);
    snprintf(tmp, sizeof(tmp), "%s.tmp", xmf);
    AddPath(out, n, MAX_WRITE, "-hc_output", h5, "temporary XDMF file", tmp);
  }
  if (ck[0]) {
    AddPath(out, n, MAX_WRITE, "-hc_checkpoint", NULL, NULL, ck);
    snprintf(tmp, sizeof(tmp), "%s.tmp", ck);
    AddPath(out, n, MAX_WRITE, "-hc_checkpoint", ck, "temporary file", tmp);
  }
  PetscFunctionReturn(0);
}

/* On rank 0: the first reason the written files cannot be written, or an empty message */
static PetscErrorCode Verdict(Cloth cloth, char *msg, size_t len)
{
  ClothPath in[MAX_READ], out[MAX_WRITE];
  PetscInt  nin, nout;
  char      a[2 * PETSC_MAX_PATH_LEN + 64], b[2 * PETSC_MAX_PATH_LEN + 64];

  PetscFunctionBegin;
  msg[0] = 0;
  PetscCall(ReadFiles(cloth, in, &nin));
  PetscCall(WrittenFiles(cloth, out, &nout));
  for (PetscInt w = 0; w < nout; w++) {
    struct stat st;

    Describe(&out[w], a, sizeof(a));
    if (!lstat(out[w].path, &st) && !S_ISREG(st.st_mode)) {
      snprintf(msg, len, "%s exists and is %s, not a regular file%s: give the name of a regular file or of a new one", a, Kind(st.st_mode),
               S_ISLNK(st.st_mode) ? " (a link is refused wherever it points)" : "");
      PetscFunctionReturn(0);
    }
    for (PetscInt r = 0; r < nin; r++) {
      /* the resubmission idiom: the checkpoint resumed from is read at set-up and replaced atomically */
      if (!out[w].what && !strcmp(out[w].option, "-hc_checkpoint") && !strcmp(in[r].option, "-hc_restart")) continue;
      if (!SameFile(out[w].path, in[r].path)) continue;
      Describe(&in[r], b, sizeof(b));
      snprintf(msg, len, "%s is the %s it reads: the run would overwrite its own input; write to another file", a, b);
      PetscFunctionReturn(0);
    }
    for (PetscInt v = 0; v < w; v++) {
      if (!SameFile(out[w].path, out[v].path)) continue;
      Describe(&out[v], b, sizeof(b));
      snprintf(msg, len, "%s is also %s: the run would write both into one file; give them different names", a, b);
      PetscFunctionReturn(0);
    }
  }
  PetscFunctionReturn(0);
}

/*
  ClothPathsCheck - before the output or a checkpoint is created: the files the run writes are
  none of its inputs, not one another, and regular files or new ones (see the top of this file).
  Collective: rank 0 looks, every rank stops with its message.
*/
PetscErrorCode ClothPathsCheck(Cloth cloth)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  PetscMPIInt rank;
  char        msg[4 * PETSC_MAX_PATH_LEN + 256];

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (!rank) PetscCall(Verdict(cloth, msg, sizeof(msg)));
  PetscCallMPI(MPI_Bcast(msg, sizeof(msg), MPI_CHAR, 0, comm));
  PetscCheck(!msg[0], comm, PETSC_ERR_USER_INPUT, "%s", msg);
  PetscFunctionReturn(0);
}
