/* Contact inside the implicit solve (-hc_contact solve): the particles a step would take into a
   collider are held on its surface through Baraff and Witkin's filtered system (constraints.c) */
#ifndef CLOTH_CONTACT_H
#define CLOTH_CONTACT_H

#include "clothimpl.h"

struct _ClothContact {
  PetscBool         solve;    /* -hc_contact solve (else project after the step) */
  PetscReal         depth;    /* -hc_contact_depth: the penetration, over the spacing, that calls for it */
  ClothContactKind *kind;     /* owned + ghosts: how this step holds the particle (NULL: contact not in the solve) */
  PetscReal        *normal;   /* owned + ghosts: the surface's normal, 3 each */
  PetscReal        *dv;       /* owned + ghosts: the prescribed part z of dv, 3 each */
  PetscReal        *removed;  /* owned: the normal speed the contact takes away */
  PetscReal        *friction; /* owned: the collider's friction coefficient */
  PetscReal        *spacing;  /* owned: the particle's shortest spring */
  PetscInt          n;        /* this step's constrained particles, all ranks */
};
typedef struct _ClothContact *ClothContact;

PETSC_INTERN PetscErrorCode          ClothContactCreate(ClothContact *);
PETSC_INTERN PetscErrorCode          ClothContactSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode          ClothContactSetUp(Cloth);
PETSC_INTERN PetscErrorCode          ClothContactTearDown(Cloth);
PETSC_INTERN PetscErrorCode          ClothContactDestroy(Cloth);
PETSC_INTERN PetscErrorCode          ClothContactReset(Cloth);
PETSC_INTERN PetscErrorCode          ClothContactDetect(Cloth, Vec, PetscBool *);
PETSC_INTERN PetscErrorCode          ClothContactFilter(Cloth, const PetscInt[], const PetscInt[], PetscScalar *, PetscScalar *, PetscInt);
PETSC_INTERN void                    ClothContactProject(Cloth, PetscInt, PetscReal[3]);
PETSC_INTERN PetscErrorCode          ClothContactEnforce(Cloth, Vec);
PETSC_INTERN PetscErrorCode          ClothContactFriction(Cloth, PetscScalar *);
PETSC_INTERN const ClothContactKind *ClothContactHeld(Cloth);

#endif
