/* The friction and thickness options every collider has */
#include "collider.h"

PetscErrorCode ClothColliderOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth, const char *name, ClothColliderSurface *surface)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);
  char     opt[64], help[128];

  PetscFunctionBegin;
  surface->friction  = 0.3;
  surface->thickness = 0.005;
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_%s_friction", name));
  PetscCall(PetscSNPrintf(help, sizeof(help), "Coulomb friction coefficient of the %s", name));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, opt, help, CLOTH_NONNEGATIVE, &surface->friction, NULL));
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_%s_thickness", name));
  PetscCall(PetscSNPrintf(help, sizeof(help), "How far particles keep off the %s's surface (m)", name));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, opt, help, CLOTH_NONNEGATIVE, &surface->thickness, NULL));
  PetscFunctionReturn(0);
}
