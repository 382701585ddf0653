/* `implicit`: Baraff-Witkin semi-implicit backward Euler with every spring in the system (but those
   between two pins), the shared step of euler.c; solved by CG with Jacobi unless told otherwise. */
#include "integrators.h"
#include "split/split.h"
#include "system/system.h"

PetscErrorCode ClothSplit_Implicit(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(ClothSplitAll(cloth, PETSC_TRUE));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothConfigureKSP_Implicit(Cloth cloth, KSP ksp)
{
  PC pc;

  PetscFunctionBegin;
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(KSPSetType(ksp, KSPCG));
  PetscCall(PCSetType(pc, PCJACOBI));
  PetscCall(KSPSetTolerances(ksp, 1e-6, PETSC_DEFAULT, PETSC_DEFAULT, 10000));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothCreate_Implicit(Cloth cloth)
{
  PetscFunctionBegin;
  cloth->ops->setup        = ClothSetUp_Euler;
  cloth->ops->split        = ClothSplit_Implicit;
  cloth->ops->configureksp = ClothConfigureKSP_Implicit;
  cloth->ops->step         = ClothStep_Euler;
  cloth->ops->estimate     = ClothEstimate_Euler;
  cloth->ops->destroy      = ClothDestroy_Euler;
  cloth->system->fallback  = PETSC_FALSE; /* a failed CG fails loudly */
  PetscFunctionReturn(0);
}
