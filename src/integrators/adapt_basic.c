/* -hc_adapt_type basic: PETSc's TSADAPTBASIC rule. A substep is accepted when its scaled error
   enorm is at most 1; the next one is h safety enorm^(-1/p), p the method's order (the error per
   unit step goes as h^p), the factor clipped to -hc_adapt_clip and the safety lowered by
   -hc_adapt_reject_safety after a rejection that follows a rejection. After a rejection the next
   -hc_adapt_time_step_increase_delay substeps do not grow (TSAdapt delays so after failed solves
   only): without it the pendulum's substeps alternated, accepted at a scaled error of 0.25, grown
   3.6 times and rejected at 3. */
#include "adapt.h"

static PetscErrorCode Choose_Basic(ClothAdapt adapt, PetscReal h, PetscReal enorm, PetscInt order, PetscBool *accept, PetscReal *next)
{
  PetscReal safety = adapt->safety, factor;

  PetscFunctionBegin;
  *accept = (PetscBool)(enorm <= 1);
  if (!*accept && adapt->rejected_last) safety *= adapt->reject_safety;
  factor = enorm > 0 ? safety * PetscPowReal(enorm, -1.0 / order) : adapt->clip[1];
  if (*accept && adapt->no_increase > 0) {
    factor = PetscMin(factor, 1);
    adapt->no_increase--;
  }
  if (!*accept) adapt->no_increase = adapt->delay;
  *next = h * PetscClipInterval(factor, adapt->clip[0], adapt->clip[1]);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAdaptCreate_Basic(ClothAdapt adapt)
{
  PetscFunctionBegin;
  adapt->choose = Choose_Basic;
  PetscFunctionReturn(0);
}
