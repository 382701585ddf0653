/* What the colliders share: push a particle out to the surface (plus the thickness) along the
   outward normal, take away the velocity into the surface (an inelastic contact), and apply
   Coulomb friction to the tangential velocity: the tangential speed drops by mu times the normal
   speed removed, and stops when it is smaller (static friction). The step has already moved the
   particle by h v: the change friction makes to v is taken back from x too (x' = x + h v' holds),
   so a particle held by static friction does not creep. */
#ifndef CLOTH_COLLIDER_H
#define CLOTH_COLLIDER_H

#include "effect.h"

typedef struct {
  PetscReal friction, thickness;
} ClothColliderSurface;

/* depth > 0: the particle is that far inside the surface, along the unit outward normal n */
static inline void ClothColliderResolve(PetscReal friction, PetscReal h, PetscReal depth, const PetscReal n[3], PetscReal x[3], PetscReal v[3])
{
  PetscReal vn, vt[3], speed;

  if (depth <= 0) return;
  for (PetscInt k = 0; k < 3; k++) x[k] += depth * n[k];
  vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
  if (vn >= 0) return; /* already leaving */
  for (PetscInt k = 0; k < 3; k++) vt[k] = v[k] - vn * n[k];
  speed = PetscSqrtReal(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]);
  for (PetscInt k = 0; k < 3; k++) {
    const PetscReal vnew = speed > -friction * vn ? vt[k] * (1 + friction * vn / speed) : 0;

    x[k] += h * (vnew - vt[k]);
    v[k] = vnew;
  }
}

/* inside PetscOptionsBegin/End: -hc_NAME_friction and -hc_NAME_thickness */
PETSC_INTERN PetscErrorCode ClothColliderOptions(PetscOptionItems *, Cloth, const char *, ClothColliderSurface *);

#endif
