/* The integrator is a type, as PETSc's own classes are: ClothSetType() or -hc_integrator picks an
   implementation registered with ClothRegister; its create function fills cloth->ops and may keep
   method data in cloth->data. A new integrator is one file and one line in ClothRegisterAll. */
#include "integrators.h"

PetscFunctionList ClothList;
static PetscBool  ClothRegisterAllCalled;

PetscErrorCode ClothRegisterAll(void)
{
  PetscFunctionBegin;
  if (ClothRegisterAllCalled) PetscFunctionReturn(0);
  ClothRegisterAllCalled = PETSC_TRUE;
  PetscCall(ClothRegister(CLOTHEXPLICIT, ClothCreate_Explicit));
  PetscCall(ClothRegister(CLOTHRK4, ClothCreate_RK4));
  PetscCall(ClothRegister(CLOTHIMPLICIT, ClothCreate_Implicit));
  PetscCall(ClothRegister(CLOTHHYBRID, ClothCreate_Hybrid));
  PetscCall(ClothRegister(CLOTHBDF2, ClothCreate_BDF2));
  PetscCall(ClothRegister(CLOTHHYBRIDBDF2, ClothCreate_HybridBDF2));
  PetscFunctionReturn(0);
}

/* With PetscFinalize: the next PetscInitialize (a Python process may start PETSc again) registers anew */
PetscErrorCode ClothRegisterAllReset(void)
{
  PetscFunctionBegin;
  PetscCall(PetscFunctionListDestroy(&ClothList));
  ClothRegisterAllCalled = PETSC_FALSE;
  PetscFunctionReturn(0);
}

/*@C
  ClothRegister - adds an integrator: `create` sets cloth->ops (and cloth->data) for it; from the
  next ClothSetType or -hc_integrator on, it can be chosen by name
@*/
PetscErrorCode ClothRegister(const char name[], PetscErrorCode (*create)(Cloth))
{
  PetscFunctionBegin;
  PetscCall(PetscFunctionListAdd(&ClothList, name, create));
  PetscFunctionReturn(0);
}

/*@C
  ClothSetType - chooses the integrator (CLOTHHYBRID, the default, CLOTHIMPLICIT, CLOTHEXPLICIT,
  CLOTHRK4, or one registered with ClothRegister); before ClothSetUp
@*/
PetscErrorCode ClothSetType(Cloth cloth, ClothType type)
{
  PetscErrorCode (*create)(Cloth);
  PetscBool same;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscValidCharPointer(type, 2);
  PetscCall(PetscObjectTypeCompare((PetscObject)cloth, type, &same));
  if (same) PetscFunctionReturn(0);
  PetscCheck(!cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE, "Set the integrator before ClothSetUp");
  PetscCall(ClothRegisterAll());
  PetscCall(PetscFunctionListFind(ClothList, type, &create));
  PetscCheck(create, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT, "-hc_integrator %s: no such integrator", type);
  if (cloth->ops->destroy) PetscCall(cloth->ops->destroy(cloth));
  PetscCall(PetscMemzero(cloth->ops, sizeof(ClothOps)));
  PetscCall(create(cloth));
  PetscCall(PetscObjectChangeTypeName((PetscObject)cloth, type));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGetType(Cloth cloth, ClothType *type)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  *type = ((PetscObject)cloth)->type_name;
  PetscFunctionReturn(0);
}
