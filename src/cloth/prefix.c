/* The options prefix: a cloth reads -PREFIXhc_nx, and every solver object it makes takes the prefix
   too (the KSPs, the matrix, the partitioner), so two cloths in one process never share options.
   Without a prefix every name is as it always was. */
#include "cloth.h"

/* The prefix can change only while nothing has been made from the options yet */
static PetscErrorCode CheckNotSetUp(Cloth cloth, const char verb[])
{
  PetscFunctionBegin;
  PetscCheck(!cloth->setupcalled, PetscObjectComm((PetscObject)cloth), PETSC_ERR_ARG_WRONGSTATE,
             "%s: the options prefix is set before ClothSetFromOptions and ClothSetUp (this cloth is set up)", verb);
  PetscFunctionReturn(0);
}

/*@C
  ClothSetOptionsPrefix - the prefix of every option the cloth reads (NULL: none), before
  ClothSetFromOptions
@*/
PetscErrorCode ClothSetOptionsPrefix(Cloth cloth, const char prefix[])
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(CheckNotSetUp(cloth, "ClothSetOptionsPrefix"));
  PetscCall(PetscObjectSetOptionsPrefix((PetscObject)cloth, prefix));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAppendOptionsPrefix(Cloth cloth, const char prefix[])
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(CheckNotSetUp(cloth, "ClothAppendOptionsPrefix"));
  PetscCall(PetscObjectAppendOptionsPrefix((PetscObject)cloth, prefix));
  PetscFunctionReturn(0);
}

/* *prefix: the cloth's own string (NULL for none), valid until the prefix changes */
PetscErrorCode ClothGetOptionsPrefix(Cloth cloth, const char *prefix[])
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscValidPointer(prefix, 2);
  PetscCall(PetscObjectGetOptionsPrefix((PetscObject)cloth, prefix));
  PetscFunctionReturn(0);
}
