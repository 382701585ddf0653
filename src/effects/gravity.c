/* Gravity: f_i = m_i g, potential energy -m_i g.x_i */
#include "effect.h"

typedef struct {
  PetscReal g[3];
} Gravity;

static PetscErrorCode AddForces_Gravity(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f)
{
  const Gravity *grav = (Gravity *)e->ctx;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    for (PetscInt c = 0; c < 3; c++) f[3 * l + c] += cloth->mass[l] * grav->g[c];
  PetscFunctionReturn(0);
}

static PetscErrorCode Energy_Gravity(ClothEffect e, Cloth cloth, const PetscReal *x, PetscReal *energy)
{
  const Gravity *grav = (Gravity *)e->ctx;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < cloth->nlocal; l++) *energy -= cloth->mass[l] * (grav->g[0] * x[3 * l] + grav->g[1] * x[3 * l + 1] + grav->g[2] * x[3 * l + 2]);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Gravity(Cloth cloth, ClothEffect e)
{
  Gravity *grav;

  PetscFunctionBegin;
  PetscCall(PetscNew(&grav));
  e->ctx     = grav; /* ClothEffectsDestroy frees it, whatever fails below */
  grav->g[2] = -9.81;
  PetscOptionsBegin(PetscObjectComm((PetscObject)cloth), ((PetscObject)cloth)->prefix, "Gravity effect", "Cloth");
  PetscCall(ClothOptionsVec3(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_gravity", "Gravitational acceleration gx,gy,gz (m/s^2)", "gx,gy,gz",
                             grav->g, NULL));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)cloth)));
  e->addforces = AddForces_Gravity;
  e->energy    = Energy_Gravity;
  PetscFunctionReturn(0);
}
