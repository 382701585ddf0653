/* Classical Runge-Kutta 4 on (x, v): the paper's explicit reference. Pinned particles keep their
   velocity (zero acceleration). Each stage sees its own time, t + c h, so forces that depend on
   time (the wind's gusts) are integrated to fourth order too. */
#include "integrators.h"

typedef struct {
  Vec Xs, Vs; /* the stage's state */
  Vec Kx, Kv; /* the weighted sums of the stages' velocities and accelerations */
} ClothRK4;

static PetscErrorCode Step_RK4(Cloth cloth, ClothStepReport *report)
{
  ClothRK4       *rk = (ClothRK4 *)cloth->data;
  const PetscReal h = cloth->dt, t = cloth->time, c[4] = {0, 0.5, 0.5, 1}, w[4] = {1.0 / 6, 2.0 / 6, 2.0 / 6, 1.0 / 6};

  PetscFunctionBegin;
  PetscCall(VecSet(rk->Kx, 0));
  PetscCall(VecSet(rk->Kv, 0));
  PetscCall(VecCopy(cloth->V, rk->Vs));
  PetscCall(VecSet(cloth->F, 0));
  for (PetscInt s = 0; s < 4; s++) {
    PetscScalar *a;

    /* stage state from the previous stage's velocity (Vs) and acceleration (F) */
    PetscCall(VecWAXPY(rk->Xs, c[s] * h, rk->Vs, cloth->X));
    PetscCall(VecWAXPY(rk->Vs, c[s] * h, cloth->F, cloth->V));
    cloth->time = t + c[s] * h;
    PetscCall(ClothComputeForces(cloth, rk->Xs, rk->Vs, cloth->F));
    PetscCall(VecGetArray(cloth->F, &a));
    for (PetscInt l = 0; l < cloth->nlocal; l++)
      for (PetscInt k = 0; k < 3; k++) a[3 * l + k] = cloth->pinned[l] ? 0 : a[3 * l + k] / cloth->mass[l];
    PetscCall(VecRestoreArray(cloth->F, &a));
    PetscCall(VecAXPY(rk->Kx, w[s], rk->Vs));
    PetscCall(VecAXPY(rk->Kv, w[s], cloth->F));
  }
  cloth->time = t; /* ClothStep advances it */
  PetscCall(VecAXPY(cloth->X, h, rk->Kx));
  PetscCall(VecAXPY(cloth->V, h, rk->Kv));
  PetscFunctionReturn(0);
}

static PetscErrorCode SetUp_RK4(Cloth cloth)
{
  ClothRK4 *rk;

  PetscFunctionBegin;
  PetscCall(PetscNew(&rk));
  PetscCall(VecDuplicate(cloth->X, &rk->Xs));
  PetscCall(VecDuplicate(cloth->X, &rk->Vs));
  PetscCall(VecDuplicate(cloth->F, &rk->Kx));
  PetscCall(VecDuplicate(cloth->F, &rk->Kv));
  cloth->data = rk;
  PetscFunctionReturn(0);
}

static PetscErrorCode Destroy_RK4(Cloth cloth)
{
  ClothRK4 *rk = (ClothRK4 *)cloth->data;

  PetscFunctionBegin;
  if (rk) {
    PetscCall(VecDestroy(&rk->Xs));
    PetscCall(VecDestroy(&rk->Vs));
    PetscCall(VecDestroy(&rk->Kx));
    PetscCall(VecDestroy(&rk->Kv));
  }
  PetscCall(PetscFree(cloth->data));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothCreate_RK4(Cloth cloth)
{
  PetscFunctionBegin;
  cloth->ops->setup   = SetUp_RK4;
  cloth->ops->step    = Step_RK4;
  cloth->ops->destroy = Destroy_RK4;
  PetscFunctionReturn(0);
}
