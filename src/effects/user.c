/* A force of the caller's (ClothAddForce): an effect that is on once added, whatever -hc_effects
   says, with no potential (its work counts in the run's external_work, work.c) and no Jacobian
   (explicit in an implicit system, like the wind). The caller's function sees Vecs, not the local
   arrays the other effects get: copies of the owned positions and velocities, and a zeroed force
   it adds to, which is then added to the cloth's. */
#include "effect.h"

typedef struct {
  ClothForceFunction force;
  void              *ctx;
  PetscErrorCode (*destroy)(void **);
  Vec X, V, F; /* owned particles, block size 3; made again when the partition changes */
} UserForce;

static PetscErrorCode DestroyVecs(UserForce *u)
{
  PetscFunctionBegin;
  PetscCall(VecDestroy(&u->X));
  PetscCall(VecDestroy(&u->V));
  PetscCall(VecDestroy(&u->F));
  PetscFunctionReturn(0);
}

/* The Vecs for this rank's nlocal particles: every rank makes them again when any rank's count changed */
static PetscErrorCode FitVecs(Cloth cloth, UserForce *u)
{
  PetscInt  n = -1;
  PetscBool changed;

  PetscFunctionBegin;
  if (u->X) PetscCall(VecGetLocalSize(u->X, &n));
  changed = (PetscBool)(n != 3 * cloth->nlocal);
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, &changed, 1, MPIU_BOOL, MPI_LOR, PetscObjectComm((PetscObject)cloth)));
  if (!changed) PetscFunctionReturn(0);
  PetscCall(DestroyVecs(u));
  PetscCall(VecCreate(PetscObjectComm((PetscObject)cloth), &u->X));
  PetscCall(VecSetSizes(u->X, 3 * cloth->nlocal, PETSC_DETERMINE));
  PetscCall(VecSetBlockSize(u->X, 3));
  PetscCall(VecSetType(u->X, VECSTANDARD));
  PetscCall(VecDuplicate(u->X, &u->V));
  PetscCall(VecDuplicate(u->X, &u->F));
  PetscFunctionReturn(0);
}

static PetscErrorCode CopyOwned(Vec to, const PetscReal *from, PetscInt n)
{
  PetscScalar *a;

  PetscFunctionBegin;
  PetscCall(VecGetArrayWrite(to, &a));
  for (PetscInt i = 0; i < n; i++) a[i] = from[i];
  PetscCall(VecRestoreArrayWrite(to, &a));
  PetscFunctionReturn(0);
}

static PetscErrorCode AddForces_User(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f)
{
  UserForce         *u    = (UserForce *)e->ctx;
  MPI_Comm           comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt     n    = 3 * cloth->nlocal;
  const PetscScalar *fu;
  PetscErrorCode     ierr;
  PetscBool          failed;

  PetscFunctionBegin;
  PetscCall(FitVecs(cloth, u));
  PetscCall(CopyOwned(u->X, x, n));
  PetscCall(CopyOwned(u->V, v, n));
  PetscCall(VecZeroEntries(u->F));
  ierr   = u->force(cloth, cloth->time, u->X, u->V, u->F, u->ctx);
  failed = (PetscBool)(ierr != 0);
  /* every rank learns that one failed, so none goes on to the next collective call alone */
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, &failed, 1, MPIU_BOOL, MPI_LOR, comm));
  PetscCall(ierr); /* this rank's own error, as it came (a Python exception stays pending) */
  PetscCheck(!failed, comm, PETSC_ERR_LIB, "The force added by ClothAddForce failed on another rank");
  PetscCall(VecGetArrayRead(u->F, &fu));
  for (PetscInt i = 0; i < n; i++) f[i] += PetscRealPart(fu[i]);
  PetscCall(VecRestoreArrayRead(u->F, &fu));
  PetscFunctionReturn(0);
}

static PetscErrorCode Destroy_User(ClothEffect e)
{
  UserForce *u = (UserForce *)e->ctx;

  PetscFunctionBegin;
  PetscCall(DestroyVecs(u));
  if (u->destroy) PetscCall(u->destroy(&u->ctx));
  PetscCall(PetscFree(e->ctx));
  PetscFunctionReturn(0);
}

/* A user force at the end of the cloth's list of effects */
PetscErrorCode ClothEffectsAddUserForce(Cloth cloth, ClothForceFunction force, void *ctx, PetscErrorCode (*destroy)(void **))
{
  ClothEffect e, *tail = &cloth->effects;
  UserForce  *u;
  PetscInt    n = 0;

  PetscFunctionBegin;
  while (*tail) {
    n += (*tail)->user;
    tail = &(*tail)->next;
  }
  PetscCall(PetscNew(&e));
  PetscCall(PetscLogEventRegister("ClothUserForce", CLOTH_CLASSID, &e->event)); /* one event for them all (PETSc finds it registered) */
  PetscCall(PetscNew(&u));
  u->force     = force;
  u->ctx       = ctx;
  u->destroy   = destroy;
  e->ctx       = u;
  e->user      = PETSC_TRUE;
  e->addforces = AddForces_User;
  e->destroy   = Destroy_User;
  PetscCall(PetscSNPrintf(e->name, sizeof(e->name), "user_force_%" PetscInt_FMT, n + 1));
  *tail = e;
  PetscFunctionReturn(0);
}
