/* The integrators' registry and what they share: one file per registered type (explicit.c,
   implicit.c, hybrid.c share euler.c's step and differ in their split; rk4.c), Newton iterations on
   backward Euler (newton.c) and the forces and energies every integrator evaluates (forces.c) */
#ifndef CLOTH_INTEGRATORS_H
#define CLOTH_INTEGRATORS_H

#include "clothimpl.h"

PETSC_INTERN PetscFunctionList ClothList;
PETSC_INTERN PetscErrorCode    ClothRegisterAll(void);
PETSC_INTERN PetscErrorCode    ClothRegisterAllReset(void);

PETSC_INTERN PetscErrorCode ClothCreate_Explicit(Cloth);
PETSC_INTERN PetscErrorCode ClothCreate_Implicit(Cloth);
PETSC_INTERN PetscErrorCode ClothCreate_Hybrid(Cloth);
PETSC_INTERN PetscErrorCode ClothCreate_RK4(Cloth);
PETSC_INTERN PetscErrorCode ClothCreate_BDF2(Cloth);
PETSC_INTERN PetscErrorCode ClothCreate_HybridBDF2(Cloth);

/* the splits and default solvers bdf2.c shares with implicit.c and hybrid.c */
PETSC_INTERN PetscErrorCode ClothSplit_Implicit(Cloth);
PETSC_INTERN PetscErrorCode ClothConfigureKSP_Implicit(Cloth, KSP);
PETSC_INTERN PetscErrorCode ClothSplit_Hybrid(Cloth);
PETSC_INTERN PetscErrorCode ClothConfigureKSP_Hybrid(Cloth, KSP);

/* the semi-implicit Euler step that explicit, implicit and hybrid share (euler.c); bdf2.c's data
   begins with its data */
typedef struct {
  Vec dv;     /* the step's change of velocity: the explicit update, then the implicit rows' solution */
  Vec Xl, Vl; /* the state a step linearised away from its start is linearised at (ClothStep_EulerAt) */
} ClothEuler;
PETSC_INTERN PetscErrorCode ClothEulerSetUpData(Cloth, ClothEuler *);
PETSC_INTERN PetscErrorCode ClothEulerDestroyData(ClothEuler *);
PETSC_INTERN PetscErrorCode ClothEstimate_Euler(Cloth, Vec, const ClothPast *, Vec, Vec, PetscInt *);
PETSC_INTERN PetscErrorCode ClothSetUp_Euler(Cloth);
PETSC_INTERN PetscErrorCode ClothStep_Euler(Cloth, ClothStepReport *);
PETSC_INTERN PetscErrorCode ClothStep_EulerAt(Cloth, Vec, ClothStepReport *);
PETSC_INTERN PetscErrorCode ClothDestroy_Euler(Cloth);

/* -hc_newton_its: Newton iterations on backward Euler (newton.c) */
typedef struct {
  PetscInt           iterations, ksp_iterations; /* linearisations (1: the paper's alone), their KSP iterations */
  PetscInt           fallbacks;                  /* of their solves */
  PetscReal          residual;                   /* |R| / (|h f| + |M v|) after them, 0 when not measured */
  KSPConvergedReason reason;                     /* of their last solve */
  PetscReal          ksp_residual;               /* of their last solve */
} ClothNewtonReport;
PETSC_INTERN PetscErrorCode ClothNewtonCreate(struct _ClothNewton **);
PETSC_INTERN PetscErrorCode ClothNewtonSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothNewtonReset(struct _ClothNewton *);
PETSC_INTERN PetscErrorCode ClothNewtonDestroy(struct _ClothNewton **);
PETSC_INTERN PetscErrorCode ClothNewtonIterate(Cloth, Vec, Vec, Vec, ClothNewtonReport *);
PETSC_INTERN PetscErrorCode ClothNewtonView(Cloth, char[], size_t);

/* blow-up detection after every step (blowup.c) */
struct _ClothBlowup {
  PetscReal        factor;              /* -hc_blowup_factor */
  PetscReal        energy_scale;        /* of the initial state */
  PetscReal        size;                /* the cloth's size: the diagonal of its initial bounding box */
  PetscReal        external_work[2];    /* the work the effects' forces at the start do over the cloth's size: all, the largest one's */
  char             external_effect[64]; /* that one's name */
  PetscObjectState initial_state[2];    /* of X and V when the initial energies were computed */
  /* the total energy's check: it may not rise more than energy_factor times the scale above the
     initial energy and the work done on the cloth (work.c) */
  PetscReal        energy_factor;   /* -hc_blowup_energy_factor */
  PetscReal        initial_energy;  /* kinetic + potential of the initial state */
  PetscReal        work_total;      /* the work done on the cloth so far in the run */
  PetscReal        power;           /* of the effects without potential and the moving pins, at the step's start (work.c) */
  PetscBool        power_known;     /* for the state power_state is of */
  PetscObjectState power_state[2];  /* of X and V */
  Vec              work_force;      /* scratch: the total force on pins that move */
  PetscReal        end_power;       /* the power at the end state of the paper's step newton.c kept */
  PetscBool        end_power_known; /* this step kept one */
};
/* how the pins move: -hc_pin_motion (pin_motion.c) */
PETSC_INTERN PetscErrorCode ClothPinMotionSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothPinMotionBegin(Cloth, PetscReal, PetscReal);
PETSC_INTERN PetscErrorCode ClothPinMotionEnd(Cloth);
PETSC_INTERN PetscBool      ClothPinsMove(Cloth);
PETSC_INTERN PetscReal      ClothPinsSpeed(Cloth);

PETSC_INTERN PetscErrorCode ClothBlowupCreate(struct _ClothBlowup **);
PETSC_INTERN PetscErrorCode ClothBlowupSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothBlowupDestroy(struct _ClothBlowup **);
PETSC_INTERN PetscErrorCode ClothBlowupSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothBlowupCheck(Cloth);
PETSC_INTERN PetscBool      ClothBlowupWithin(Cloth, PetscReal, PetscReal);

/* the work done on the cloth from outside its energy (work.c) */
PETSC_INTERN PetscErrorCode ClothWorkBegin(Cloth);
PETSC_INTERN PetscErrorCode ClothWorkOfStep(Cloth, Vec, Vec, PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothStepGainsEnergy(Cloth, Vec, Vec, const PetscReal[2], PetscBool *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothWorkEnd(Cloth);
PETSC_INTERN PetscErrorCode ClothWorkReset(struct _ClothBlowup *);

/* -hc_adapt_tol: error-controlled substeps (adapt.c; the struct in adapt.h) */
PETSC_INTERN PetscErrorCode ClothAdaptCreate(struct _ClothAdapt **);
PETSC_INTERN PetscErrorCode ClothAdaptSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothAdaptSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothAdaptReset(struct _ClothAdapt *);
PETSC_INTERN PetscErrorCode ClothAdaptDestroy(struct _ClothAdapt **);
PETSC_INTERN PetscErrorCode ClothAdaptStep(Cloth, ClothStepReport *);
PETSC_INTERN PetscErrorCode ClothAdaptRegisterAll(void);
PETSC_INTERN PetscErrorCode ClothAdaptRegisterAllReset(void);

/* forces and energies (forces.c) */
PETSC_INTERN PetscErrorCode ClothComputeForces(Cloth, Vec, Vec, Vec);
PETSC_INTERN PetscErrorCode ClothComputeImplicitForces(Cloth, Vec, Vec, Vec);
PETSC_INTERN PetscErrorCode ClothComputeEnergies(Cloth, PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothComputeEnergiesAt(Cloth, Vec, Vec, PetscReal *, PetscReal *);

#endif
