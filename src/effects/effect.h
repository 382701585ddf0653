/* The small interface every effect implements. The scene names its effects (-hc_effects); only
   those are built, so an effect the scene does not name costs nothing. */
#ifndef CLOTH_EFFECT_H
#define CLOTH_EFFECT_H

#include "clothimpl.h"
#include "parallel/parallel.h"

/* A collider's shape, as the output's /colliders/<name> group describes it (docs/output.md):
   a type and up to four named real arrays stored as attributes */
typedef struct {
  const char *type; /* "sphere", "plane" or "mesh" */
  PetscInt    n;
  const char *names[4];
  PetscInt    lens[4];
  PetscInt    cols[4]; /* > 1: the array is lens/cols rows of cols values */
  PetscReal   values[4][24];
} ClothShape;

struct _ClothEffect {
  char          name[64];
  PetscBool     user; /* a force of the caller's (ClothAddForce, user.c), kept when the scene's effects are made again */
  PetscLogEvent event;
  void         *ctx;
  /* add the effect's force on each owned particle; x, v are local forms (owned, then ghosts) */
  PetscErrorCode (*addforces)(ClothEffect, Cloth, const PetscReal *, const PetscReal *, PetscReal *);
  /* d f_i/d x_i and d f_i/d v_i of each owned particle, 9 values each, added to Jx and Jv, for the
     implicit rows (NULL: the effect is always explicit) */
  PetscErrorCode (*addjacobian)(ClothEffect, Cloth, const PetscReal *, const PetscReal *, PetscReal *, PetscReal *);
  /* a collider: the signed clearance of a point beyond its surface and thickness (negative:
     inside) and the unit outward normal there, the direction to push along (NULL: not a collider) */
  void (*clearance)(ClothEffect, const PetscReal[3], PetscReal *, PetscReal[3]);
  PetscReal friction;  /* a collider's Coulomb friction coefficient */
  PetscReal thickness; /* a collider's: the clearance counts it (a particle is inside the body itself below -thickness) */
  /* a collider's shape for the output (NULL: not a collider) */
  PetscErrorCode (*shape)(ClothEffect, ClothShape *);
  /* this rank's share of the effect's potential energy (NULL: none) */
  PetscErrorCode (*energy)(ClothEffect, Cloth, const PetscReal *, PetscReal *);
  /* an effect that corrects the step's motion (self-collision): stepbegin keeps what it needs of
     the start state, stepend corrects the end state after the update and the colliders'
     projection, and says what it did in the report (NULL: neither) */
  PetscErrorCode (*stepbegin)(ClothEffect, Cloth);
  PetscErrorCode (*stepend)(ClothEffect, Cloth, ClothStepReport *);
  /* marks the owned particles whose rows the effect's Jacobian needs this step: the split makes
     them implicit whatever the criterion says (NULL: none) */
  PetscErrorCode (*implicit)(ClothEffect, Cloth, PetscBool *);
  PetscErrorCode (*destroy)(ClothEffect); /* NULL: ctx is freed */
  ClothEffect next;
};

PETSC_INTERN PetscErrorCode ClothEffectCreate_Gravity(Cloth, ClothEffect);
PETSC_INTERN PetscErrorCode ClothEffectCreate_Drag(Cloth, ClothEffect);
PETSC_INTERN PetscErrorCode ClothEffectCreate_Wind(Cloth, ClothEffect);
PETSC_INTERN PetscErrorCode ClothEffectCreate_Plane(Cloth, ClothEffect);
PETSC_INTERN PetscErrorCode ClothEffectCreate_Sphere(Cloth, ClothEffect);
PETSC_INTERN PetscErrorCode ClothEffectCreate_Box(Cloth, ClothEffect);
PETSC_INTERN PetscErrorCode ClothEffectCreate_Self(Cloth, ClothEffect);

/* the caller's forces (user.c) */
PETSC_INTERN PetscErrorCode ClothEffectsAddUserForce(Cloth, ClothForceFunction, void *, PetscErrorCode (*)(void **));

/* the list (effects.c) */
PETSC_INTERN PetscErrorCode ClothEffectsCreate(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsRegisteredName(PetscInt, const char **);
PETSC_INTERN PetscErrorCode ClothEffectsAddForces(Cloth, const PetscReal *, const PetscReal *, PetscReal *, const PetscBool *);
PETSC_INTERN PetscErrorCode ClothEffectsEnergy(Cloth, const PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsAddWorkForces(Cloth, const PetscReal *, const PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsHaveJacobian(Cloth, PetscBool *);
PETSC_INTERN PetscErrorCode ClothEffectsAddJacobian(Cloth, const PetscReal *, const PetscReal *, PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsConstrain(Cloth, const ClothContactKind *);
PETSC_INTERN PetscErrorCode ClothEffectsStepBegin(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsMarkImplicit(Cloth, PetscBool *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothEffectsStepEnd(Cloth, ClothStepReport *);
PETSC_INTERN PetscErrorCode ClothEffectsHaveColliders(Cloth, PetscBool *);
PETSC_INTERN void           ClothEffectsClearance(Cloth, const PetscReal[3], PetscReal *, PetscReal[3], PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsTestJacobian(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsCheckStart(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsForceTotals(Cloth, PetscReal *, PetscReal *, const char **);
PETSC_INTERN PetscErrorCode ClothEffectsWriteShapes(Cloth, PetscErrorCode (*)(Cloth, const char *, const void *, void *), void *);
PETSC_INTERN PetscErrorCode ClothEffectsDestroy(Cloth);

#endif
