/* Classical Runge-Kutta 4 on (x, v): the paper's explicit reference. Pinned particles keep their
   velocity (zero acceleration). Each stage sees its own time, t + c h, so forces that depend on
   time (the wind's gusts) are integrated to fourth order too. */
#include "clothimpl.h"

PetscErrorCode ClothStepRK4(Cloth cloth)
{
  const PetscReal h = cloth->dt, t = cloth->time, c[4] = {0, 0.5, 0.5, 1}, w[4] = {1.0 / 6, 2.0 / 6, 2.0 / 6, 1.0 / 6};

  PetscFunctionBegin;
  PetscCall(VecSet(cloth->Kx, 0));
  PetscCall(VecSet(cloth->Kv, 0));
  PetscCall(VecCopy(cloth->V, cloth->Vs));
  PetscCall(VecSet(cloth->F, 0));
  for (PetscInt s = 0; s < 4; s++) {
    PetscScalar *a;

    /* stage state from the previous stage's velocity (Vs) and acceleration (F) */
    PetscCall(VecWAXPY(cloth->Xs, c[s] * h, cloth->Vs, cloth->X));
    PetscCall(VecWAXPY(cloth->Vs, c[s] * h, cloth->F, cloth->V));
    cloth->time = t + c[s] * h;
    PetscCall(ClothComputeForces(cloth, cloth->Xs, cloth->Vs, cloth->F));
    PetscCall(VecGetArray(cloth->F, &a));
    for (PetscInt l = 0; l < cloth->nlocal; l++)
      for (PetscInt k = 0; k < 3; k++) a[3 * l + k] = cloth->pinned[l] ? 0 : a[3 * l + k] / cloth->mass[l];
    PetscCall(VecRestoreArray(cloth->F, &a));
    PetscCall(VecAXPY(cloth->Kx, w[s], cloth->Vs));
    PetscCall(VecAXPY(cloth->Kv, w[s], cloth->F));
  }
  cloth->time = t; /* ClothStep advances it */
  PetscCall(VecAXPY(cloth->X, h, cloth->Kx));
  PetscCall(VecAXPY(cloth->V, h, cloth->Kv));
  PetscFunctionReturn(0);
}
