/* The friction and thickness options every collider has */
#include "collide.h"

PetscErrorCode ClothContactOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth, const char *name, ClothContact *contact)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);
  char     opt[64], help[128];

  PetscFunctionBegin;
  contact->friction  = 0.3;
  contact->thickness = 0.005;
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_%s_friction", name));
  PetscCall(PetscSNPrintf(help, sizeof(help), "Coulomb friction coefficient of the %s", name));
  PetscCall(PetscOptionsReal(opt, help, "", contact->friction, &contact->friction, NULL));
  PetscCheck(contact->friction >= 0 && !PetscIsInfOrNanReal(contact->friction), comm, PETSC_ERR_USER_INPUT, "%s must be finite and non-negative, not %g", opt, (double)contact->friction);
  PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_%s_thickness", name));
  PetscCall(PetscSNPrintf(help, sizeof(help), "How far particles keep off the %s's surface (m)", name));
  PetscCall(PetscOptionsReal(opt, help, "", contact->thickness, &contact->thickness, NULL));
  PetscCheck(contact->thickness >= 0 && !PetscIsInfOrNanReal(contact->thickness), comm, PETSC_ERR_USER_INPUT, "%s must be finite and non-negative, not %g", opt, (double)contact->thickness);
  PetscFunctionReturn(0);
}
