/* Checkpoints and restart. A checkpoint is a small HDF5 file holding everything a step depends
   on: positions and velocities in input order, the step (time is step dt), and the blow-up
   check's energy scale. It is written whole to FILE.tmp, closed, synced, and only then renamed
   over FILE, so a run killed while writing one leaves the previous checkpoint as it was.
   -hc_restart FILE reads one back after set-up: the same options resume the run bit for bit on
   the same number of ranks (docs/output.md). */
#include "io.h"
#include "h5io.h"
#include "split/split.h"
#include "system/system.h"
#include "integrators/integrators.h"
#include "integrators/adapt.h"
#include "parallel/parallel.h"
#include <fcntl.h>
#include <unistd.h>

#define CHECKPOINT_FORMAT "hycloth checkpoint 1"

/* -hc_adapt_tol's controller: its next substep, what it holds back after a rejection, and the past
   velocities of its estimates */
static PetscErrorCode AdaptWrite(Cloth cloth, const char tmp[], hid_t file)
{
  ClothAdapt adapt = cloth->adapt;
  double     next = adapt->h, h[2] = {adapt->past.h[0], adapt->past.h[1]};
  PetscInt   counts[3] = {adapt->past.n, adapt->no_increase, adapt->rejected_last};

  PetscFunctionBegin;
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "adapt_next_dt", H5T_NATIVE_DOUBLE, &next));
  if (!adapt->tol) PetscFunctionReturn(0);
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "adapt_past", H5T_NATIVE_PETSCINT, &counts[0]));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "adapt_no_increase", H5T_NATIVE_PETSCINT, &counts[1]));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "adapt_rejected_last", H5T_NATIVE_PETSCINT, &counts[2]));
  for (PetscInt k = 0; k < adapt->past.n; k++) {
    char name[32];

    PetscCall(PetscSNPrintf(name, sizeof(name), "adapt_velocity_%d", (int)k + 1));
    PetscCall(ClothH5WriteNatural(cloth, tmp, file, name, adapt->past.v[k]));
    PetscCall(PetscSNPrintf(name, sizeof(name), "adapt_dt_%d", (int)k + 1));
    PetscCall(ClothH5WriteAttribute(cloth, tmp, file, name, H5T_NATIVE_DOUBLE, &h[k]));
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode AdaptRead(Cloth cloth, const char path[], hid_t file)
{
  ClothAdapt adapt = cloth->adapt;
  double     value;
  PetscInt   counts[3];

  PetscFunctionBegin;
  if (H5Aexists(file, "adapt_next_dt") > 0) {
    PetscCall(ClothH5ReadAttribute(cloth, path, file, "adapt_next_dt", H5T_NATIVE_DOUBLE, &value));
    adapt->h = value;
  }
  if (!adapt->tol || H5Aexists(file, "adapt_past") <= 0) PetscFunctionReturn(0);
  PetscCall(ClothH5ReadAttribute(cloth, path, file, "adapt_past", H5T_NATIVE_PETSCINT, &counts[0]));
  PetscCall(ClothH5ReadAttribute(cloth, path, file, "adapt_no_increase", H5T_NATIVE_PETSCINT, &counts[1]));
  PetscCall(ClothH5ReadAttribute(cloth, path, file, "adapt_rejected_last", H5T_NATIVE_PETSCINT, &counts[2]));
  PetscCheck(counts[0] >= 0 && counts[0] <= 2, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_UNEXPECTED,
             "-hc_restart %s: adapt_past is %" PetscInt_FMT ", not 0, 1 or 2: the file is damaged", path, counts[0]);
  adapt->no_increase   = counts[1];
  adapt->rejected_last = (PetscBool)(counts[2] != 0);
  for (PetscInt k = 0; k < counts[0]; k++) {
    char name[32];

    if (!adapt->past.v[k]) PetscCall(VecDuplicate(cloth->V, &adapt->past.v[k]));
    PetscCall(PetscSNPrintf(name, sizeof(name), "adapt_velocity_%d", (int)k + 1));
    PetscCall(ClothH5ReadNatural(cloth, path, file, name, adapt->past.v[k]));
    PetscCall(PetscSNPrintf(name, sizeof(name), "adapt_dt_%d", (int)k + 1));
    PetscCall(ClothH5ReadAttribute(cloth, path, file, name, H5T_NATIVE_DOUBLE, &value));
    adapt->past.h[k] = value;
  }
  adapt->past.n = counts[0];
  PetscFunctionReturn(0);
}

PetscErrorCode ClothCheckpointWrite(Cloth cloth)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  char        tmp[PETSC_MAX_PATH_LEN + 8];
  const char *path = cloth->run.checkpoint;
  hid_t       fapl, fcpl, file;
  PetscMPIInt rank, size;
  int         ranks, failed = 0;
  double t = cloth->time, dt = cloth->dt, scale = cloth->blowup->energy_scale, stagnated = cloth->system->stagnated_at, initial = cloth->blowup->initial_energy,
         work = cloth->blowup->work_total;

  PetscFunctionBegin;
  PetscCall(ClothPathsCheck(cloth)); /* with -hc_output none, this is the first file the run creates */
  PetscCall(PetscLogEventBegin(CLOTH_Output, cloth, 0, 0, 0));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp", path));
  fapl = ClothH5FileAccess(cloth);
  fcpl = ClothH5FileCreation();
  file = H5Fcreate(tmp, H5F_ACC_TRUNC, fcpl, fapl);
  H5Pclose(fcpl);
  H5Pclose(fapl);
  PetscCheck(file >= 0, comm, PETSC_ERR_FILE_OPEN, "-hc_checkpoint %s: cannot create %s (does its directory exist, is it writable?)", path, tmp);
  ranks                      = size;
  cloth->run.checkpoint_open = PETSC_TRUE; /* until it is closed: an error in between leaves it open (ClothDestroy) */
  PetscCall(ClothH5WriteStringAttribute(cloth, tmp, file, "format", CHECKPOINT_FORMAT));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "step", H5T_NATIVE_PETSCINT, &cloth->step));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "time", H5T_NATIVE_DOUBLE, &t));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "dt", H5T_NATIVE_DOUBLE, &dt));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "particles", H5T_NATIVE_PETSCINT, &cloth->layout.np_global));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "springs_structural", H5T_NATIVE_PETSCINT, &cloth->layout.counts[CLOTH_STRUCTURAL]));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "springs_shear", H5T_NATIVE_PETSCINT, &cloth->layout.counts[CLOTH_SHEAR]));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "springs_bending", H5T_NATIVE_PETSCINT, &cloth->layout.counts[CLOTH_BENDING]));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "energy_scale", H5T_NATIVE_DOUBLE, &scale));
  /* what the solver policy remembers: a resumed run chooses as the uninterrupted one */
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "solver_stagnated_at", H5T_NATIVE_DOUBLE, &stagnated));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "ranks", H5T_NATIVE_INT, &ranks));
  PetscCall(ClothH5WriteStringAttribute(cloth, tmp, file, "integrator", ((PetscObject)cloth)->type_name));
  PetscCall(ClothH5WriteStringAttribute(cloth, tmp, file, "settings", cloth->run.settings));
  PetscCall(ClothH5WriteNatural(cloth, tmp, file, "position", cloth->X));
  PetscCall(ClothH5WriteNatural(cloth, tmp, file, "velocity", cloth->V));
  /* the integrator's history (bdf2's state before this one) and the controller's next substep: a
     resumed run steps as the uninterrupted one */
  if (cloth->ops->history) {
    Vec        Xprev, Vprev;
    PetscReal *hprev;

    PetscCall(cloth->ops->history(cloth, &Xprev, &Vprev, &hprev));
    if (*hprev > 0) {
      double h = *hprev;

      PetscCall(ClothH5WriteNatural(cloth, tmp, file, "position_previous", Xprev));
      PetscCall(ClothH5WriteNatural(cloth, tmp, file, "velocity_previous", Vprev));
      PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "dt_previous", H5T_NATIVE_DOUBLE, &h));
    }
  }
  PetscCall(AdaptWrite(cloth, tmp, file));
  /* the total-energy check's balance (blowup.c), after the state: a disk that fills in the state's
     datasets fails there as before, where the ranks fail alike */
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "initial_energy", H5T_NATIVE_DOUBLE, &initial));
  PetscCall(ClothH5WriteAttribute(cloth, tmp, file, "work_done", H5T_NATIVE_DOUBLE, &work));
  cloth->run.checkpoint_open = PETSC_FALSE;
  ClothH5Check(cloth, H5Fclose(file), tmp, "close the file");
  /* on disk before it replaces the last good one; the rename is atomic */
  if (!rank) {
    int fd = open(tmp, O_RDONLY);

    failed = fd < 0 || fsync(fd) != 0;
    if (fd >= 0) close(fd);
    if (!failed) failed = rename(tmp, path) != 0 ? 2 : 0;
  }
  PetscCallMPI(MPI_Bcast(&failed, 1, MPI_INT, 0, comm));
  PetscCheck(!failed, comm, PETSC_ERR_FILE_WRITE, "-hc_checkpoint %s: cannot %s %s (disk full?); the previous checkpoint is untouched", path,
             failed == 2 ? "rename to it from" : "sync", tmp);
  PetscCall(PetscLogEventEnd(CLOTH_Output, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

static PetscErrorCode CheckCount(Cloth cloth, hid_t file, const char *name, PetscInt mine)
{
  PetscInt theirs;

  PetscFunctionBegin;
  PetscCall(ClothH5ReadAttribute(cloth, cloth->run.restart, file, name, H5T_NATIVE_PETSCINT, &theirs));
  PetscCheck(theirs == mine, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
             "-hc_restart %s was written for another cloth: %s %" PetscInt_FMT ", this run has %" PetscInt_FMT " (give the options of the run that wrote it)",
             cloth->run.restart, name, theirs, mine);
  PetscFunctionReturn(0);
}

/* The options of the run that wrote the checkpoint against this run's (io/resume.c); a checkpoint
   written before options were recorded has none, and only its counts and -hc_dt are compared */
static PetscErrorCode CheckSettings(Cloth cloth, hid_t file)
{
  const size_t len = 1 << 16;
  char        *theirs, problem[4096];
  int          ranks = 0;

  PetscFunctionBegin;
  if (H5Aexists(file, "settings") <= 0) PetscFunctionReturn(0);
  PetscCall(PetscMalloc1(len, &theirs));
  PetscCall(ClothH5ReadStringAttribute(cloth, file, "settings", theirs, len));
  if (H5Aexists(file, "ranks") > 0) PetscCall(ClothH5ReadAttribute(cloth, cloth->run.restart, file, "ranks", H5T_NATIVE_INT, &ranks));
  PetscCall(ClothResumeCompare(cloth, cloth->run.restart, theirs, ranks, problem, sizeof(problem)));
  PetscCall(PetscFree(theirs));
  PetscCheck(!problem[0], PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT, "%s", problem);
  PetscFunctionReturn(0);
}

/* The state, step and energy scale of the checkpoint file, open (ClothRestartRead closes it) */
static PetscErrorCode RestartReadFile(Cloth cloth, hid_t file)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  const char *path = cloth->run.restart;
  char        format[64];
  double      dt, scale;
  PetscInt    step;

  PetscFunctionBegin;
  PetscCall(ClothH5ReadStringAttribute(cloth, file, "format", format, sizeof(format)));
  if (strcmp(format, CHECKPOINT_FORMAT)) {
    SETERRQ(comm, PETSC_ERR_USER_INPUT,
            "-hc_restart %s is not a hycloth checkpoint (its format is '%s'; an output file is not one: write checkpoints with -hc_checkpoint FILE)", path,
            format);
  }
  PetscCall(CheckCount(cloth, file, "particles", cloth->layout.np_global));
  PetscCall(CheckCount(cloth, file, "springs_structural", cloth->layout.counts[CLOTH_STRUCTURAL]));
  PetscCall(CheckCount(cloth, file, "springs_shear", cloth->layout.counts[CLOTH_SHEAR]));
  PetscCall(CheckCount(cloth, file, "springs_bending", cloth->layout.counts[CLOTH_BENDING]));
  PetscCall(ClothH5ReadAttribute(cloth, path, file, "dt", H5T_NATIVE_DOUBLE, &dt));
  /* time is step dt: another step would break the run's clock and its effects' (gusts) */
  PetscCheck(dt == cloth->dt, comm, PETSC_ERR_USER_INPUT, "-hc_restart %s was written with -hc_dt %g; this run has -hc_dt %g", path, dt, (double)cloth->dt);
  PetscCall(ClothH5ReadAttribute(cloth, path, file, "step", H5T_NATIVE_PETSCINT, &step));
  PetscCheck(step >= 0 && step < cloth->steps, comm, PETSC_ERR_USER_INPUT,
             "-hc_restart %s is at step %" PetscInt_FMT ", not before -hc_steps %" PetscInt_FMT ": nothing to run (raise -hc_steps to go on)", path, step,
             cloth->steps);
  PetscCall(CheckSettings(cloth, file));
  PetscCall(ClothH5ReadAttribute(cloth, path, file, "energy_scale", H5T_NATIVE_DOUBLE, &scale));
  if (H5Aexists(file, "solver_stagnated_at") > 0) {
    double stagnated;

    PetscCall(ClothH5ReadAttribute(cloth, path, file, "solver_stagnated_at", H5T_NATIVE_DOUBLE, &stagnated));
    cloth->system->stagnated_at = stagnated;
  }
  PetscCall(ClothH5ReadNatural(cloth, path, file, "position", cloth->X));
  PetscCall(ClothH5ReadNatural(cloth, path, file, "velocity", cloth->V));
  {
    const PetscScalar *x, *v;
    PetscInt           n;
    PetscBool          finite = PETSC_TRUE, all;

    PetscCall(VecGetLocalSize(cloth->X, &n));
    PetscCall(VecGetArrayRead(cloth->X, &x));
    PetscCall(VecGetArrayRead(cloth->V, &v));
    for (PetscInt i = 0; i < n; i++)
      if (PetscIsInfOrNanScalar(x[i]) || PetscIsInfOrNanScalar(v[i])) finite = PETSC_FALSE;
    PetscCall(VecRestoreArrayRead(cloth->V, &v));
    PetscCall(VecRestoreArrayRead(cloth->X, &x));
    PetscCall(MPIU_Allreduce(&finite, &all, 1, MPIU_BOOL, MPI_LAND, comm));
    PetscCheck(all, comm, PETSC_ERR_FILE_UNEXPECTED, "-hc_restart %s holds a state that is not finite: it is damaged", path);
  }
  if (cloth->ops->history && H5Lexists(file, "position_previous", H5P_DEFAULT) > 0) {
    Vec        Xprev, Vprev;
    PetscReal *hprev;
    double     h;

    PetscCall(cloth->ops->history(cloth, &Xprev, &Vprev, &hprev));
    PetscCall(ClothH5ReadNatural(cloth, path, file, "position_previous", Xprev));
    PetscCall(ClothH5ReadNatural(cloth, path, file, "velocity_previous", Vprev));
    PetscCall(ClothH5ReadAttribute(cloth, path, file, "dt_previous", H5T_NATIVE_DOUBLE, &h));
    *hprev = h;
  }
  PetscCall(AdaptRead(cloth, path, file));
  cloth->step                 = step;
  cloth->run.restart_step     = step;
  cloth->time                 = step * cloth->dt; /* as ClothStep computes it */
  cloth->blowup->energy_scale = scale;
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothGhostUpdate(cloth, cloth->V));
  PetscCall(ClothComputeEnergies(cloth, &cloth->stats.kinetic_energy, &cloth->stats.potential_energy));
  /* the total-energy check goes on from the run's start (a checkpoint from before it: from here) */
  cloth->blowup->initial_energy = cloth->stats.kinetic_energy + cloth->stats.potential_energy;
  cloth->blowup->work_total     = 0;
  if (H5Aexists(file, "initial_energy") > 0) {
    double initial, work;

    PetscCall(ClothH5ReadAttribute(cloth, path, file, "initial_energy", H5T_NATIVE_DOUBLE, &initial));
    PetscCall(ClothH5ReadAttribute(cloth, path, file, "work_done", H5T_NATIVE_DOUBLE, &work));
    cloth->blowup->initial_energy = initial;
    cloth->blowup->work_total     = work;
  }
  cloth->stats.step = step;
  cloth->stats.time = cloth->time;
  PetscCall(PetscInfo(cloth, "Restarted from %s at step %" PetscInt_FMT "\n", path, step));
  PetscFunctionReturn(0);
}

/* After set-up: the checkpoint -hc_restart names. The file is closed whether it is taken or
   refused: a refused one left open would hold HDF5's memory and the file in a process that goes on
   (Python) */
PetscErrorCode ClothRestartRead(Cloth cloth)
{
  hid_t          fapl, file;
  PetscErrorCode ierr;

  PetscFunctionBegin;
  fapl = ClothH5FileAccess(cloth);
  file = H5Fopen(cloth->run.restart, H5F_ACC_RDONLY, fapl);
  H5Pclose(fapl);
  PetscCheck(file >= 0, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_OPEN, "-hc_restart %s: cannot open it as an HDF5 file (does it exist?)",
             cloth->run.restart);
  ierr = RestartReadFile(cloth, file);
  ClothH5Close(file);
  PetscCall(ierr);
  PetscFunctionReturn(0);
}
