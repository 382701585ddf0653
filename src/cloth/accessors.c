/* Setters and getters of the Cloth object */
#include "cloth.h"
#include "system/system.h"
#include "model/model.h"
#include "parallel/parallel.h"
#include "effects/effect.h"
#include "integrators/integrators.h"

PetscErrorCode ClothSetTimeStep(Cloth cloth, PetscReal dt)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(dt > 0 && !PetscIsInfOrNanReal(dt), PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_OUTOFRANGE, "Time step must be finite and positive, not %g",
             (double)dt);
  cloth->dt = dt;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSetSteps(Cloth cloth, PetscInt steps)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(steps > 0, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_OUTOFRANGE, "Steps must be positive, not %" PetscInt_FMT, steps);
  cloth->steps = steps;
  PetscFunctionReturn(0);
}

/* The -hc_steps total that ClothRun goes to */
PetscErrorCode ClothGetSteps(Cloth cloth, PetscInt *steps)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  *steps = cloth->steps;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetTime(Cloth cloth, PetscReal *time, PetscInt *step)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  if (time) *time = cloth->time;
  if (step) *step = cloth->step;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetStats(Cloth cloth, ClothStats *stats)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  *stats = cloth->stats;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetTimeStep(Cloth cloth, PetscReal *dt)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscValidRealPointer(dt, 2);
  *dt = cloth->dt;
  PetscFunctionReturn(0);
}

/* The masses of the owned particles in partition order (the order of ClothGetPositions, one value
   per particle), in a new Vec the caller destroys */
PetscErrorCode ClothGetMasses(Cloth cloth, Vec *M)
{
  PetscScalar *m;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscValidPointer(M, 2);
  /* a force of the caller's is first called inside ClothSetUp, once the particles are shared out */
  PetscCheck(cloth->mass, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetUp first: the particles are not shared out before");
  PetscCall(VecCreateMPI(PetscObjectComm((PetscObject)cloth), cloth->nlocal, PETSC_DETERMINE, M));
  PetscCall(VecGetArrayWrite(*M, &m));
  for (PetscInt l = 0; l < cloth->nlocal; l++) m[l] = cloth->mass[l];
  PetscCall(VecRestoreArrayWrite(*M, &m));
  PetscFunctionReturn(0);
}

/*@C
  ClothAddForce - adds a force of the caller's to every force evaluation of every integrator (each
  stage of rk4, the right-hand side of the implicit ones, the Newton iterations' residual, the
  energy check's power): force(cloth, t, X, V, F, ctx) adds to F. X and V are copies of the owned
  particles' positions and velocities and F starts at zero (block size 3, partition order, as
  ClothGetPositions), so a change to X or V changes nothing. It has no Jacobian: in an implicit
  system it is explicit, on the right-hand side only, like the wind. It has no potential either,
  so its work counts in the run's external_work, as the wind's does, and the total-energy check
  allows for it. Collective: force is called on every rank at once (an error on one rank fails
  the evaluation on all). destroy(&ctx), if given, is called when the cloth is destroyed. Stays
  across ClothSetFromOptions; logged as ClothUserForce.
@*/
PetscErrorCode ClothAddForce(Cloth cloth, ClothForceFunction force, void *ctx, PetscErrorCode (*destroy)(void **))
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(force, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_NULL, "ClothAddForce: the force function is NULL");
  PetscCall(ClothEffectsAddUserForce(cloth, force, ctx, destroy));
  cloth->blowup->power_known = PETSC_FALSE; /* the power at the next step's start includes it */
  PetscFunctionReturn(0);
}

/* Particles and springs per family of the whole cloth (after ClothSetUp) */
PetscErrorCode ClothGetCounts(Cloth cloth, PetscInt *np, PetscInt counts[CLOTH_NUM_FAMILIES])
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetUp first");
  if (np) *np = cloth->layout.np_global;
  if (counts)
    for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++) counts[f] = cloth->layout.counts[f];
  PetscFunctionReturn(0);
}

/* The KSP, the matrix and the state Vecs below are the cloth's own, borrowed: a caller that keeps
   one past ClothDestroy, or past the step that replaces the matrix, takes a reference of its own
   (PetscObjectReference; the Python bindings always do). The KSP is NULL before ClothSetUp and
   for the explicit integrators, the matrix until a step has implicit springs. */
PetscErrorCode ClothGetKSP(Cloth cloth, KSP *ksp)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  *ksp = cloth->system->ksp;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetMatrix(Cloth cloth, Mat *A)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  *A = cloth->system->A;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetPositions(Cloth cloth, Vec *X)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetUp first: the state does not exist before");
  *X = cloth->X;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothRestorePositions(Cloth cloth, Vec *X)
{
  PetscFunctionBegin;
  *X = NULL;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetVelocities(Cloth cloth, Vec *V)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetUp first: the state does not exist before");
  *V = cloth->V;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothRestoreVelocities(Cloth cloth, Vec *V)
{
  PetscFunctionBegin;
  *V = NULL;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetNaturalPositions(Cloth cloth, Vec *X)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetUp first: the state does not exist before");
  PetscCall(ClothToNatural(cloth, cloth->X, X));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetNaturalVelocities(Cloth cloth, Vec *V)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetUp first: the state does not exist before");
  PetscCall(ClothToNatural(cloth, cloth->V, V));
  PetscFunctionReturn(0);
}

/* A mesh of the caller's instead of the grid: the same on every rank */
PetscErrorCode ClothSetParticles(Cloth cloth, PetscInt np, const PetscReal X[], const PetscReal mass[])
{
  ClothMesh *mesh = &cloth->mesh;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(!cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Set the particles before ClothSetUp");
  PetscCheck(np > 0, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_OUTOFRANGE, "Need at least one particle, not %" PetscInt_FMT, np);
  PetscCall(ClothMeshDestroy(mesh));
  mesh->np = mesh->np_global = np; /* whole on every rank (ClothMeshKeepBlock cuts it) */
  PetscCall(PetscMalloc3(3 * np, &mesh->X, np, &mesh->mass, np, &mesh->pinned));
  for (PetscInt p = 0; p < np; p++) {
    for (PetscInt c = 0; c < 3; c++) {
      PetscCheck(!PetscIsInfOrNanReal(X[3 * p + c]), PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_OUTOFRANGE,
                 "Particle %" PetscInt_FMT " has a non-finite coordinate", p);
      mesh->X[3 * p + c] = X[3 * p + c];
    }
    mesh->mass[p]   = mass[p];
    mesh->pinned[p] = PETSC_FALSE;
  }
  cloth->shape.user_mesh = PETSC_TRUE;
  /* the default pins are the grid's corners: a given mesh pins by ClothSetPinned (-hc_pins given stays, and is refused at set-up) */
  if (!cloth->pins.names_given) PetscCall(PetscStrncpy(cloth->pins.names, "none", sizeof(cloth->pins.names)));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSetSprings(Cloth cloth, PetscInt ns, const PetscInt ends[], const ClothSpringFamily family[])
{
  ClothMesh *mesh = &cloth->mesh;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCheck(cloth->shape.user_mesh, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Call ClothSetParticles first");
  PetscCall(PetscFree2(mesh->ends, mesh->family));
  PetscCall(PetscMalloc2(2 * ns, &mesh->ends, ns, &mesh->family));
  for (PetscInt s = 0; s < ns; s++) {
    const PetscInt a = ends[2 * s], b = ends[2 * s + 1];

    PetscCheck(a >= 0 && a < mesh->np && b >= 0 && b < mesh->np && a != b, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_OUTOFRANGE,
               "Spring %" PetscInt_FMT " joins particles %" PetscInt_FMT " and %" PetscInt_FMT ": need two different particles in 0..%" PetscInt_FMT, s, a, b,
               mesh->np - 1);
    PetscCheck(family[s] >= CLOTH_STRUCTURAL && family[s] <= CLOTH_BENDING, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_OUTOFRANGE,
               "Spring %" PetscInt_FMT " has family %d: need 0 (structural), 1 (shear) or 2 (bending)", s, (int)family[s]);
    mesh->ends[2 * s]     = a;
    mesh->ends[2 * s + 1] = b;
    mesh->family[s]       = family[s];
  }
  mesh->ns = mesh->ns_global = ns;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSetPinned(Cloth cloth, PetscInt n, const PetscInt idx[])
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(PetscFree(cloth->pins.indices));
  PetscCall(PetscMalloc1(n, &cloth->pins.indices));
  PetscCall(PetscArraycpy(cloth->pins.indices, idx, n));
  cloth->pins.n = n;
  PetscFunctionReturn(0);
}
