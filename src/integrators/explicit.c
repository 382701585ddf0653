/* `explicit`: symplectic Euler, v' = v + h f/m, x' = x + h v'. The shared semi-implicit Euler step
   (euler.c) with every spring explicit: no split, no system. */
#include "integrators.h"

PetscErrorCode ClothCreate_Explicit(Cloth cloth)
{
  PetscFunctionBegin;
  cloth->ops->setup    = ClothSetUp_Euler;
  cloth->ops->step     = ClothStep_Euler;
  cloth->ops->estimate = ClothEstimate_Euler;
  cloth->ops->destroy  = ClothDestroy_Euler;
  PetscFunctionReturn(0);
}
