/* -hc_adapt_type basic: PETSc's TSADAPTBASIC rule. A substep is accepted when its scaled error
   enorm is at most 1; the next one is h safety enorm^(-1/(p+1)), p the method's order (its local
   error goes as h^(p+1)), the factor clipped to -hc_adapt_clip and the safety lowered by
   -hc_adapt_reject_safety after a rejection that follows a rejection. */
#include "adapt.h"

static PetscErrorCode Choose_Basic(ClothAdapt adapt, PetscReal h, PetscReal enorm, PetscInt order, PetscBool *accept, PetscReal *next)
{
  PetscReal safety = adapt->safety, factor;

  PetscFunctionBegin;
  *accept = (PetscBool)(enorm <= 1);
  if (!*accept && adapt->rejected_last) safety *= adapt->reject_safety;
  factor = enorm > 0 ? safety * PetscPowReal(enorm, -1.0 / (order + 1)) : adapt->clip[1];
  *next  = h * PetscClipInterval(factor, adapt->clip[0], adapt->clip[1]);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAdaptCreate_Basic(ClothAdapt adapt)
{
  PetscFunctionBegin;
  adapt->choose = Choose_Basic;
  PetscFunctionReturn(0);
}
