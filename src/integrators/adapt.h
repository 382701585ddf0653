/* -hc_adapt_tol: the step-size controller (adapt.c) and its types (adapt_basic.c) */
#ifndef CLOTH_ADAPT_H
#define CLOTH_ADAPT_H

#include "clothimpl.h"

#define CLOTHADAPTBASIC "basic"

struct _ClothAdapt {
  char type[64]; /* -hc_adapt_type */
  /* the type's choice: whether a substep of size h with the scaled error enorm (1: the tolerance)
     of a method of this order is accepted, and the next substep's size */
  PetscErrorCode (*choose)(struct _ClothAdapt *, PetscReal, PetscReal, PetscInt, PetscBool *, PetscReal *);
  PetscReal tol;           /* -hc_adapt_tol (0: fixed steps) */
  PetscReal safety;        /* -hc_adapt_safety */
  PetscReal reject_safety; /* -hc_adapt_reject_safety */
  PetscReal clip[2];       /* -hc_adapt_clip */
  PetscReal scale_failed;  /* -hc_adapt_scale_solve_failed */
  PetscReal dt_min;        /* -hc_adapt_dt_min */
  PetscInt  max_rejects;   /* -hc_adapt_max_rejects */
  PetscReal h;             /* the next substep's size (0: -hc_dt); checkpoints keep it */
  PetscBool rejected_last; /* the last substep tried was rejected */
  Vec       X0, V0, E;     /* a substep's start, and its error estimate */
};
typedef struct _ClothAdapt *ClothAdapt;

PETSC_INTERN PetscErrorCode ClothAdaptCreate_Basic(ClothAdapt);

#endif
