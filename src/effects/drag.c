/* Air drag, linear, per particle: f_i = -c m_i v_i, so every particle falls at the terminal
   velocity g/c. Its velocity Jacobian -c m_i I enters the implicit rows. */
#include "effect.h"

typedef struct {
  PetscReal c; /* 1/s */
} Drag;

static PetscErrorCode AddForces_Drag(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f)
{
  const PetscReal c = ((Drag *)e->ctx)->c;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    for (PetscInt k = 0; k < 3; k++) f[3 * l + k] -= c * cloth->mass[l] * v[3 * l + k];
  PetscFunctionReturn(0);
}

static PetscErrorCode AddJacobian_Drag(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *Jx, PetscReal *Jv)
{
  const PetscReal c = ((Drag *)e->ctx)->c;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    for (PetscInt k = 0; k < 3; k++) Jv[9 * l + 4 * k] -= c * cloth->mass[l];
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Drag(Cloth cloth, ClothEffect e)
{
  Drag *drag;

  PetscFunctionBegin;
  PetscCall(PetscNew(&drag));
  e->ctx  = drag; /* ClothEffectsDestroy frees it, whatever fails below */
  drag->c = 0.5;
  PetscOptionsBegin(PetscObjectComm((PetscObject)cloth), ((PetscObject)cloth)->prefix, "Air drag effect", "Cloth");
  PetscCall(ClothOptionsReal(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_drag_coefficient",
                             "Linear air drag per unit mass c (1/s): f = -c m v", CLOTH_NONNEGATIVE, &drag->c, NULL));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)cloth)));
  e->addforces   = AddForces_Drag;
  e->addjacobian = AddJacobian_Drag;
  PetscFunctionReturn(0);
}
