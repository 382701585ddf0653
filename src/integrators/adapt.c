/* -hc_adapt_tol TOL: error-controlled steps. A step of -hc_dt is then taken as substeps whose
   sizes a controller chooses, so that the integrator's estimate of each substep's local error in
   position (its estimate op: euler.c, bdf2.c) stays below TOL times the cloth's size L (the
   diagonal of its initial bounding box) per simulated second. -hc_dt stays the output's and the checkpoints' step: every step
   ends at its time, so output frames land where -hc_output_every puts them, and it is the largest
   substep.

   The norm is PETSc's weighted RMS (TSErrorWeightedNorm with NORM_2) over the free particles, with
   no relative tolerance and the absolute one TOL L per simulated second: a substep of size h may
   err by TOL L h / (1 s) in position, so that over a run of T seconds the errors add up to at most
   TOL L T / (1 s): enorm = sqrt(mean |e_i|^2) / (TOL L h / (1 s)). Measured on the pendulum over
   1 s (hybrid): errors of 0.97, 1.35, 1.24 and 1.50 times TOL at TOL 1e-1 to 1e-4. A bound per
   substep instead lets the error grow with their number (TOL 1e-4 ended 3.4e-2 off); a bound per
   run would make the trajectory depend on -hc_steps (a restart of a shorter run would differ).
   -hc_adapt_velocity_horizon H adds a velocity error ev as the distance H ev it moves the
   particle, e_i = (ex_i, H ev_i); it is off by default: backward Euler's velocity errors are
   those of the stiff modes it damps, which move the particles little, and at H = 0.1 s the
   pendulum's errors came out 3 to 7 times below TOL at 10 to 100 times the cost. A substep is
   rejected and retried smaller when enorm > 1, when its solve failed, or when its end state fails
   the blow-up check's energy bound (blowup.c) or is not finite; the state and the integrator's
   history go back to before it (its rollback op). The controller is a type (-hc_adapt_type, one
   registered: basic, adapt_basic.c). Without -hc_adapt_tol a step is one substep of -hc_dt, as
   before. */
#include "integrators.h"
#include "adapt.h"
#include "system/system.h"
#include "contact/contact.h"
#include "effects/effect.h"
#include "parallel/parallel.h"

/* the time the tolerance is per (s) */
#define ADAPT_SECOND 1.0

static PetscFunctionList ClothAdaptList;

PetscErrorCode ClothAdaptRegisterAll(void)
{
  PetscFunctionBegin;
  if (ClothAdaptList) PetscFunctionReturn(0);
  PetscCall(PetscFunctionListAdd(&ClothAdaptList, CLOTHADAPTBASIC, ClothAdaptCreate_Basic));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAdaptRegisterAllReset(void)
{
  PetscFunctionBegin;
  PetscCall(PetscFunctionListDestroy(&ClothAdaptList));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAdaptCreate(ClothAdapt *adapt)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(adapt));
  /* TSAdapt's defaults */
  (*adapt)->safety        = 0.9;
  (*adapt)->reject_safety = 0.5;
  (*adapt)->clip[0]       = 0.1;
  (*adapt)->clip[1]       = 10;
  (*adapt)->scale_failed  = 0.25;
  (*adapt)->max_rejects   = 50;
  (*adapt)->delay         = 1;
  (*adapt)->horizon       = 0;
  PetscCall(PetscStrncpy((*adapt)->type, CLOTHADAPTBASIC, sizeof((*adapt)->type)));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAdaptDestroy(ClothAdapt *adapt)
{
  PetscFunctionBegin;
  if (!*adapt) PetscFunctionReturn(0);
  PetscCall(ClothAdaptReset(*adapt));
  PetscCall(PetscFree(*adapt));
  PetscFunctionReturn(0);
}

/* The vectors of the ranks' particles (a repartition makes them again); the options and the next size stay */
PetscErrorCode ClothAdaptReset(ClothAdapt adapt)
{
  PetscFunctionBegin;
  PetscCall(VecDestroy(&adapt->X0));
  PetscCall(VecDestroy(&adapt->V0));
  PetscCall(VecDestroy(&adapt->Ex));
  PetscCall(VecDestroy(&adapt->Ev));
  PetscCall(VecDestroy(&adapt->past.v[0]));
  PetscCall(VecDestroy(&adapt->past.v[1]));
  adapt->past.n = 0;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothAdaptSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm   comm  = PetscObjectComm((PetscObject)cloth);
  ClothAdapt adapt = cloth->adapt;
  PetscInt   two   = 2;
  PetscBool  set;

  PetscFunctionBegin;
  PetscCall(ClothAdaptRegisterAll());
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_adapt_tol",
                             "Error-controlled substeps: the estimated local error in position of a substep of h stays below this fraction of the cloth's "
                             "size times h over 1 s: the error allowed per simulated second (0: fixed steps of -hc_dt)",
                             CLOTH_NONNEGATIVE, &adapt->tol, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_adapt_velocity_horizon",
                             "A velocity error counts as the distance it moves a particle in this time (s) (0: positions only)", CLOTH_NONNEGATIVE,
                             &adapt->horizon, NULL));
  PetscCall(ClothOptionsFList(PetscOptionsObject, "-hc_adapt_type", "The step-size controller of -hc_adapt_tol", "ClothAdapt", ClothAdaptList, adapt->type,
                              sizeof(adapt->type), NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_adapt_safety", "The controller's safety factor (as -ts_adapt_safety)", CLOTH_POSITIVE,
                             &adapt->safety, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_adapt_reject_safety",
                             "The extra safety factor after a rejected substep (as -ts_adapt_reject_safety)", CLOTH_POSITIVE, &adapt->reject_safety, NULL));
  PetscCall(ClothOptionsRealArray(PetscOptionsObject, "-hc_adapt_clip", "The fastest decrease and increase of the substep, low,high (as -ts_adapt_clip)",
                                  adapt->clip, &two, &set));
  PetscCall(ClothOptionsRequire((PetscBool)(!set || (two == 2 && adapt->clip[0] > 0 && adapt->clip[0] < 1 && adapt->clip[1] > 1)),
                                "-hc_adapt_clip takes two numbers low,high with 0 < low < 1 < high; not %g,%g", (double)adapt->clip[0],
                                (double)(two == 2 ? adapt->clip[1] : 0)));
  PetscCall(
    ClothOptionsReal(PetscOptionsObject, comm, "-hc_adapt_scale_solve_failed",
                     "A substep whose solve failed, or whose end fails the energy check, is retried this much smaller (as -ts_adapt_scale_solve_failed)",
                     CLOTH_POSITIVE, &adapt->scale_failed, NULL));
  PetscCall(
    ClothOptionsReal(PetscOptionsObject, comm, "-hc_adapt_dt_min", "The smallest substep (s); 0: -hc_dt / 1e8", CLOTH_NONNEGATIVE, &adapt->dt_min, NULL));
  PetscCall(
    ClothOptionsInt(PetscOptionsObject, comm, "-hc_adapt_max_rejects", "Substeps rejected in a row before the run stops", 1, &adapt->max_rejects, NULL));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_adapt_time_step_increase_delay", "Accepted substeps after a rejection that may not grow", 0,
                            &adapt->delay, NULL));
  PetscCall(ClothOptionsRequire((PetscBool)(adapt->safety <= 1 && adapt->reject_safety <= 1),
                                "-hc_adapt_safety and -hc_adapt_reject_safety are at most 1; not %g and %g", (double)adapt->safety,
                                (double)adapt->reject_safety));
  PetscCall(ClothOptionsRequire((PetscBool)(adapt->scale_failed < 1), "-hc_adapt_scale_solve_failed must be below 1; not %g", (double)adapt->scale_failed));
  PetscFunctionReturn(0);
}

/* After the integrator is chosen: it must estimate its error, and failed solves become retries */
PetscErrorCode ClothAdaptSetUp(Cloth cloth)
{
  ClothAdapt adapt = cloth->adapt;
  PetscErrorCode (*create)(ClothAdapt);

  PetscFunctionBegin;
  PetscCall(ClothPinMotionSetUp(cloth)); /* -hc_pin_motion twist: its axis, and the initial pins' velocity */
  if (adapt->tol == 0) PetscFunctionReturn(0);
  PetscCheck(cloth->ops->estimate, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
             "-hc_adapt_tol: -hc_integrator %s has no error estimate; use explicit, implicit, hybrid, bdf2 or hybrid_bdf2", ((PetscObject)cloth)->type_name);
  PetscCall(PetscFunctionListFind(ClothAdaptList, adapt->type, &create));
  PetscCall(create(adapt));
  if (adapt->dt_min == 0) adapt->dt_min = cloth->dt * 1e-8;
  cloth->system->fail_retry = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* One substep from t to t_end = t + h: the integrator's step, the colliders' projection, the end
   state's energies and the work done on the cloth in it. The energies come before the work: their
   reading of X's ghosts changes its state, and the work keeps the end's power for the state it
   recorded (work.c) */
static PetscErrorCode Substep(Cloth cloth, PetscReal t, PetscReal h, PetscReal t_end, ClothStepReport *report)
{
  PetscFunctionBegin;
  cloth->time = t;
  cloth->dt   = h;
  PetscCall(ClothPinMotionBegin(cloth, t, h)); /* -hc_pin_motion twist: the pins' velocities to their points at t + h */
  PetscCall(ClothWorkBegin(cloth));            /* what wind, drag and moving pins do is counted (work.c) */
  PetscCall(ClothEffectsStepBegin(cloth));     /* self-collision keeps the start */
  PetscCall(cloth->ops->step(cloth, report));
  PetscCall(ClothEffectsConstrain(cloth, ClothContactHeld(cloth)));
  PetscCall(ClothPinMotionEnd(cloth));
  PetscCall(ClothEffectsStepEnd(cloth, report)); /* self-collision corrects the motion from the start */
  cloth->time = t_end;
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothComputeEnergies(cloth, &report->energies[0], &report->energies[1]));
  PetscCall(ClothWorkEnd(cloth));
  PetscFunctionReturn(0);
}

/* sqrt(mean over free particles of |e_i|^2) / (TOL L h / (1 s)), e_i = (ex_i, H ev_i) */
static PetscErrorCode ErrorNorm(Cloth cloth, PetscReal h, PetscReal *enorm)
{
  ClothAdapt         adapt = cloth->adapt;
  const PetscInt     nfree = cloth->layout.np_global - cloth->layout.npinned_global;
  const PetscScalar *ex, *ev;
  PetscReal          local = 0, sum;

  PetscFunctionBegin;
  PetscCall(VecGetArrayRead(adapt->Ex, &ex));
  PetscCall(VecGetArrayRead(adapt->Ev, &ev));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (!cloth->pinned[l])
      for (PetscInt c = 0; c < 3; c++) local += PetscSqr(PetscRealPart(ex[3 * l + c])) + PetscSqr(adapt->horizon * PetscRealPart(ev[3 * l + c]));
  PetscCall(VecRestoreArrayRead(adapt->Ev, &ev));
  PetscCall(VecRestoreArrayRead(adapt->Ex, &ex));
  PetscCallMPI(MPIU_Allreduce(&local, &sum, 1, MPIU_REAL, MPIU_SUM, PetscObjectComm((PetscObject)cloth)));
  *enorm = PetscSqrtReal(sum / PetscMax(1, nfree)) / (adapt->tol * cloth->blowup->size * h / ADAPT_SECOND);
  PetscFunctionReturn(0);
}

/* An accepted substep of h from velocity V0: V0 joins the past */
static PetscErrorCode Remember(ClothAdapt adapt, PetscReal h)
{
  Vec oldest = adapt->past.v[1];

  PetscFunctionBegin;
  adapt->past.v[1] = adapt->past.v[0];
  adapt->past.h[1] = adapt->past.h[0];
  adapt->past.v[0] = oldest;
  if (!adapt->past.v[0]) PetscCall(VecDuplicate(adapt->V0, &adapt->past.v[0]));
  PetscCall(VecCopy(adapt->V0, adapt->past.v[0]));
  adapt->past.h[0] = h;
  adapt->past.n    = PetscMin(2, adapt->past.n + 1);
  PetscFunctionReturn(0);
}

/* What the step's substeps add up to: the solves' work over every attempt, the rest the last accepted one's */
static void Accumulate(ClothStepReport *step, const ClothStepReport *sub, PetscBool accepted)
{
  const PetscInt its = step->ksp_iterations + sub->ksp_iterations, newton = step->newton_iterations + sub->newton_iterations,
                 fallbacks = step->ksp_fallbacks + sub->ksp_fallbacks, substeps = step->substeps, rejected = step->rejected_substeps,
                 integrator = step->integrator_fallbacks + (accepted ? sub->integrator_fallbacks : 0),
                 self[3]    = {step->self_contacts + (accepted ? sub->self_contacts : 0), step->self_impacts + (accepted ? sub->self_impacts : 0),
                               step->self_frozen + (accepted ? sub->self_frozen : 0)};
  const PetscReal dt_min = step->dt_min, dt_max = step->dt_max, err = step->error_estimate;

  if (accepted) *step = *sub;
  step->ksp_iterations       = its;
  step->newton_iterations    = newton;
  step->ksp_fallbacks        = fallbacks;
  step->substeps             = substeps;
  step->rejected_substeps    = rejected;
  step->integrator_fallbacks = integrator;
  step->self_contacts        = self[0]; /* summed over the accepted substeps */
  step->self_impacts         = self[1];
  step->self_frozen          = self[2];
  step->dt_min               = dt_min;
  step->dt_max               = dt_max;
  step->error_estimate       = err;
}

/*
  ClothAdaptStep - takes the step from cloth->time to (step + 1) dt: one substep of -hc_dt, or,
  with -hc_adapt_tol, the controller's substeps
*/
PetscErrorCode ClothAdaptStep(Cloth cloth, ClothStepReport *report)
{
  ClothAdapt      adapt = cloth->adapt;
  const PetscReal H = cloth->dt, end = (cloth->step + 1) * H;
  PetscReal       t      = cloth->time;
  PetscBool       landed = PETSC_FALSE;

  PetscFunctionBegin;
  if (adapt->tol == 0) {
    PetscCall(Substep(cloth, t, H, end, report));
    report->substeps = 1;
    report->dt_min = report->dt_max = H;
    PetscFunctionReturn(0);
  }
  if (!adapt->Ex) {
    PetscCall(VecDuplicate(cloth->X, &adapt->X0));
    PetscCall(VecDuplicate(cloth->V, &adapt->V0));
    PetscCall(VecDuplicate(cloth->F, &adapt->Ex));
    PetscCall(VecDuplicate(cloth->F, &adapt->Ev));
  }
  report->dt_min = PETSC_MAX_REAL;
  while (!landed) {
    const PetscReal left = end - t, want = adapt->h > 0 ? PetscMin(adapt->h, H) : H;
    /* the rest of the step in equal parts no longer than asked for: the last one lands on its end, with no sliver */
    const PetscReal parts = PetscCeilReal(left / want * (1 - 1e-10)), h = left / PetscMax(1, parts);
    const PetscBool last = (PetscBool)(parts <= 1);
    const PetscReal work = cloth->blowup->work_total;
    ClothStepReport sub;
    PetscReal       enorm  = PETSC_INFINITY, next;
    PetscBool       accept = PETSC_FALSE, estimated = PETSC_FALSE;

    PetscCall(PetscMemzero(&sub, sizeof(sub)));
    PetscCall(VecCopy(cloth->X, adapt->X0));
    PetscCall(VecCopy(cloth->V, adapt->V0));
    PetscCall(Substep(cloth, t, h, last ? end : t + h, &sub));
    if (sub.ksp_reason >= 0 && ClothBlowupWithin(cloth, sub.energies[0], sub.energies[1])) {
      PetscInt order;

      PetscCall(cloth->ops->estimate(cloth, adapt->V0, &adapt->past, adapt->Ex, adapt->Ev, &order));
      PetscCall(ErrorNorm(cloth, h, &enorm));
      PetscCall(adapt->choose(adapt, h, enorm, order, &accept, &next));
      estimated = PETSC_TRUE;
    } else next = h * adapt->scale_failed;
    if (!accept && h <= adapt->dt_min * (1 + PETSC_SQRT_MACHINE_EPSILON)) {
      /* as TSAdapt: at the smallest substep the estimate no longer rejects; a failure still does */
      PetscCheck(estimated, PetscObjectComm((PetscObject)cloth), PETSC_ERR_NOT_CONVERGED,
                 "Step %" PetscInt_FMT
                 " (t = %g): a substep of %g s, the smallest (-hc_adapt_dt_min), %s; lower -hc_adapt_dt_min or look at the solver (-ksp_monitor)",
                 cloth->step + 1, (double)t, (double)h, sub.ksp_reason < 0 ? "still fails its solve" : "still fails the energy check");
      accept = PETSC_TRUE;
    }
    if (estimated)
      PetscCall(PetscInfo(cloth, "Step %" PetscInt_FMT ", t = %g: substep of %g s %s, scaled error %g; next %g s\n", cloth->step + 1, (double)t, (double)h,
                          accept ? "accepted" : "rejected", (double)enorm, (double)next));
    else
      PetscCall(PetscInfo(cloth, "Step %" PetscInt_FMT ", t = %g: substep of %g s rejected, %s; next %g s\n", cloth->step + 1, (double)t, (double)h,
                          sub.ksp_reason < 0 ? "its solve failed" : "its end fails the energy check", (double)next));

    Accumulate(report, &sub, accept);
    adapt->rejected_last = (PetscBool)!accept;
    adapt->h             = PetscMax(next, adapt->dt_min);
    if (accept) {
      PetscCall(Remember(adapt, h));
      adapt->rejects = 0;
      report->substeps++;
      report->dt_min         = PetscMin(report->dt_min, h);
      report->dt_max         = PetscMax(report->dt_max, h);
      report->error_estimate = PetscMax(report->error_estimate, enorm * adapt->tol);
      t                      = last ? end : t + h;
      landed                 = last;
      continue;
    }
    /* rejected: back to where it started */
    report->rejected_substeps++;
    PetscCheck(++adapt->rejects <= adapt->max_rejects, PetscObjectComm((PetscObject)cloth), PETSC_ERR_NOT_CONVERGED,
               "Step %" PetscInt_FMT " (t = %g): %" PetscInt_FMT " substeps rejected in a row (-hc_adapt_max_rejects), the last of %g s with %s",
               cloth->step + 1, (double)t, adapt->rejects, (double)h,
               estimated            ? "an estimated error above -hc_adapt_tol"
               : sub.ksp_reason < 0 ? "a failed solve"
                                    : "an end state failing the energy check");
    PetscCall(VecCopy(adapt->X0, cloth->X));
    PetscCall(VecCopy(adapt->V0, cloth->V));
    PetscCall(ClothGhostUpdate(cloth, cloth->X));
    PetscCall(ClothGhostUpdate(cloth, cloth->V));
    cloth->blowup->work_total = work;
    cloth->time               = t;
    if (cloth->ops->rollback) PetscCall(cloth->ops->rollback(cloth));
  }
  cloth->dt = H;
  PetscFunctionReturn(0);
}
