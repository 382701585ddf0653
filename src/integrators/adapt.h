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
  PetscReal horizon;       /* -hc_adapt_velocity_horizon: a velocity error counts as the distance it moves a particle in this time */
  PetscReal safety;        /* -hc_adapt_safety */
  PetscReal reject_safety; /* -hc_adapt_reject_safety */
  PetscReal clip[2];       /* -hc_adapt_clip */
  PetscReal scale_failed;  /* -hc_adapt_scale_solve_failed */
  PetscReal dt_min;        /* -hc_adapt_dt_min */
  PetscInt  max_rejects;   /* -hc_adapt_max_rejects */
  PetscInt  delay;         /* -hc_adapt_time_step_increase_delay */
  PetscInt  no_increase;   /* accepted substeps still to come that may not grow (after a rejection) */
  PetscInt  rejects;       /* rejected in a row */
  PetscReal h;             /* the next substep's size (0: -hc_dt); checkpoints keep it */
  PetscBool rejected_last; /* the last substep tried was rejected */
  Vec       X0, V0;        /* a substep's start */
  Vec       Ex, Ev;        /* its error estimate, in position and velocity */
  ClothPast past;          /* the accepted substeps' start velocities before V0 */
};
typedef struct _ClothAdapt *ClothAdapt;

PETSC_INTERN PetscErrorCode ClothAdaptCreate_Basic(ClothAdapt);

#endif
