static char help[] = "hycloth: mass-spring cloth with the locally adaptive hybrid explicit/implicit integration.\n"
                     "A scene is a YAML file of options: hycloth -options_file_yaml meshes/scene.yaml [-hc_... overrides]\n\n";

#include <hycloth.h>
#include <time.h>

/* how long a rank whose run failed waits for the others to finish too (seconds) */
#define FAILED_RANK_WAIT 10.0

/* Everything between PetscInitialize and the cloth's destruction; PETSc has printed the message of
   an error it returns */
static PetscErrorCode Run(Cloth cloth, int argc, char **argv)
{
  PetscFunctionBegin;
  PetscCall(ClothSetFromOptions(cloth));
  PetscCall(ClothSetUp(cloth));
  PetscCall(ClothCheckSceneKeys(cloth, argc, argv));
  PetscCall(ClothRun(cloth));
  PetscFunctionReturn(0);
}

/* PETSc's own handler on the first rank of the error's communicator (it prints the message);
   3.18's sleeps 10 s on the other ranks and exits, here they return the error as the first does,
   quietly, so that every rank can end the run cleanly */
static PetscErrorCode ErrorHandler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n, PetscErrorType p, const char *mess, void *ctx)
{
  static PetscBool quiet = PETSC_FALSE; /* this rank does not print the error being passed up */
  PetscMPIInt      rank  = 0;

  if (p == PETSC_ERROR_INITIAL) {
    if (comm != PETSC_COMM_SELF) MPI_Comm_rank(comm, &rank);
    quiet = (PetscBool)(rank != 0);
  }
  return quiet ? n : PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
}

/* A failed run still ends with ClothDestroy and PetscFinalize (so -malloc_dump reports what it
   left allocated) when every rank reached the end: errors of bad input are collective. A rank
   that failed alone would leave the others waiting in a collective call, so after a while it
   aborts them all, as PETSc's handler does for an error in main. A rank that ran well waits. */
static void AgreeOrAbort(MPI_Comm comm, PetscErrorCode *err)
{
  MPI_Request     req;
  int             mine = (int)*err, worst = 0, done = 0;
  const double    start = MPI_Wtime();
  struct timespec pause = {0, 1000000};

  MPI_Iallreduce(&mine, &worst, 1, MPI_INT, MPI_MAX, comm, &req);
  while (!done && (!mine || MPI_Wtime() - start < FAILED_RANK_WAIT)) {
    MPI_Test(&req, &done, MPI_STATUS_IGNORE);
    if (!done) nanosleep(&pause, NULL);
  }
  if (!done) MPI_Abort(MPI_COMM_WORLD, mine);
  *err = (PetscErrorCode)worst;
}

int main(int argc, char **argv)
{
  Cloth          cloth;
  MPI_Comm       fate; /* the end-of-run agreement's own, apart from PETSc's collective calls */
  PetscErrorCode err, destroyed;

  /* MPI first, so that a broken scene file is reported once and every rank exits cleanly */
  MPI_Init(&argc, &argv);
  if (ClothCheckSceneFiles(MPI_COMM_WORLD, argc, argv)) {
    MPI_Finalize();
    return 1;
  }
  MPI_Comm_dup(MPI_COMM_WORLD, &fate);
  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(PetscPushErrorHandler(ErrorHandler, NULL));
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  err = Run(cloth, argc, argv);
  AgreeOrAbort(fate, &err);
  destroyed = ClothDestroy(&cloth);
  /* an output file it could not close without harm (ClothOutputClose): end as a kill would */
  if (destroyed) MPI_Abort(MPI_COMM_WORLD, err ? err : destroyed);
  PetscCall(PetscPopErrorHandler());
  PetscCall(PetscFinalize());
  MPI_Comm_free(&fate);
  MPI_Finalize(); /* PETSc leaves MPI to whoever started it */
  return err ? (int)PetscMin(err, 255) : 0;
}
