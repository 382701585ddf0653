/* The work done on the cloth from outside its energy: by the effects that have no potential (wind,
   drag) and by pins that move. Their power at a state (X, V) is
     P = sum over free particles of f_i . v_i + sum over pinned ones of -F_i . u,
   f_i the forces of those effects, F_i the springs' and effects' force on a pinned particle moving
   at u (the pin holds it with -F_i; u is its velocity in the step, pin_motion.c). A step is credited with h max(P_start, P_end): backward Euler
   meets its energy inequality with the end state's forces (h P_end for the pins), a wind evaluated
   at the start does its work with the start's force, and a step is never credited with more than
   the larger of the two powers over its whole length (the start's force times the end's velocity,
   tried first, let the first gusts of a flag at 1/30 s gain 0.4 S above the wind's largest possible
   work, tests/test_stability.py). The total-energy check (blowup.c) and the acceptance of the
   paper's linearised step (newton.c) count it. */
#include "integrators.h"
#include "effects/effect.h"
#include "parallel/parallel.h"

/* the energy a step may gain, in units of the cloth's energy scale: round-off */
#define ENERGY_ROUNDOFF 1e-10

/* Whether anything in the scene does such work */
static PetscBool WorkDone(Cloth cloth)
{
  PetscBool active = ClothPinsMove(cloth);

  for (ClothEffect e = cloth->effects; e; e = e->next) active = (PetscBool)(active || (e->addforces && !e->energy));
  return active;
}

/* P at (X, V) (their ghosts are updated) */
static PetscErrorCode Power(Cloth cloth, Vec X, Vec V, PetscReal *power)
{
  struct _ClothBlowup *b    = cloth->blowup;
  const PetscBool      pins = ClothPinsMove(cloth);
  Vec                  Xl, Vl;
  const PetscScalar   *x, *v, *F;
  PetscReal           *f, local = 0;

  PetscFunctionBegin;
  if (!b->work_force) PetscCall(VecDuplicate(cloth->F, &b->work_force));
  /* the total force, for the pins' (it updates the ghosts) */
  if (pins) PetscCall(ClothComputeForces(cloth, X, V, b->work_force));
  else {
    PetscCall(ClothGhostUpdate(cloth, X));
    PetscCall(ClothGhostUpdate(cloth, V));
  }
  PetscCall(PetscCalloc1(3 * cloth->nlocal, &f));
  PetscCall(VecGhostGetLocalForm(X, &Xl));
  PetscCall(VecGhostGetLocalForm(V, &Vl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(Vl, &v));
  PetscCall(ClothEffectsAddWorkForces(cloth, x, v, f));
  PetscCall(VecGetArrayRead(b->work_force, &F));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    for (PetscInt c = 0; c < 3; c++) local += cloth->pinned[l] ? (pins ? -PetscRealPart(F[3 * l + c]) * v[3 * l + c] : 0) : f[3 * l + c] * v[3 * l + c];
  PetscCall(VecRestoreArrayRead(b->work_force, &F));
  PetscCall(VecRestoreArrayRead(Vl, &v));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(V, &Vl));
  PetscCall(VecGhostRestoreLocalForm(X, &Xl));
  PetscCall(PetscFree(f));
  PetscCallMPI(MPIU_Allreduce(&local, power, 1, MPIU_REAL, MPIU_SUM, PetscObjectComm((PetscObject)cloth)));
  PetscFunctionReturn(0);
}

/* At the step's start: the power there (the last step's end power, unless the state was changed
   since, as Python may) */
PetscErrorCode ClothWorkBegin(Cloth cloth)
{
  struct _ClothBlowup *b = cloth->blowup;
  PetscObjectState     x, v;
  PetscBool            same;

  PetscFunctionBegin;
  b->end_power_known = PETSC_FALSE;
  if (!WorkDone(cloth)) PetscFunctionReturn(0);
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &x));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &v));
  /* every rank decides alike (a state changed on one rank only, as a checkpoint's read can) */
  same = (PetscBool)(b->power_known && x == b->power_state[0] && v == b->power_state[1]);
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, &same, 1, MPIU_BOOL, MPI_LAND, PetscObjectComm((PetscObject)cloth)));
  if (same) PetscFunctionReturn(0);
  PetscCall(Power(cloth, cloth->X, cloth->V, &b->power));
  b->power_known = PETSC_TRUE;
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &b->power_state[0]));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &b->power_state[1]));
  PetscFunctionReturn(0);
}

/* The work of this step if it ends at (X, V); *end (if given): the power there */
PetscErrorCode ClothWorkOfStep(Cloth cloth, Vec X, Vec V, PetscReal *work, PetscReal *end)
{
  PetscReal power = 0;

  PetscFunctionBegin;
  *work = 0;
  if (WorkDone(cloth)) {
    PetscCall(Power(cloth, X, V, &power));
    *work = cloth->dt * PetscMax(cloth->blowup->power, power);
  }
  if (end) *end = power;
  PetscFunctionReturn(0);
}

/* Whether a step from the energies start[] (kinetic, potential) to (X, V), whose ghosts are
   current, gains energy beyond the work done on the cloth in it (round-off of the energy scale
   allowed: newton.c keeps the paper's step, bdf2.c its own, where it does not); *end: the power at
   (X, V) */
PetscErrorCode ClothStepGainsEnergy(Cloth cloth, Vec X, Vec V, const PetscReal start[2], PetscBool *gains, PetscReal *end)
{
  PetscReal k, p, work;

  PetscFunctionBegin;
  PetscCall(ClothComputeEnergiesAt(cloth, X, V, &k, &p));
  PetscCall(ClothWorkOfStep(cloth, X, V, &work, end));
  *gains = (PetscBool) !(k + p <= start[0] + start[1] + work + ENERGY_ROUNDOFF * cloth->blowup->energy_scale);
  PetscFunctionReturn(0);
}

/* After the step: its work, added to the run's; its end power is the next step's start's */
PetscErrorCode ClothWorkEnd(Cloth cloth)
{
  struct _ClothBlowup *b = cloth->blowup;
  PetscReal            end, work;
  PetscBool            colliders;

  PetscFunctionBegin;
  if (!WorkDone(cloth)) PetscFunctionReturn(0);
  PetscCall(ClothEffectsHaveColliders(cloth, &colliders));
  if (b->end_power_known && !colliders) { /* the step ended where newton.c measured it */
    end  = b->end_power;
    work = cloth->dt * PetscMax(b->power, end);
  } else PetscCall(ClothWorkOfStep(cloth, cloth->X, cloth->V, &work, &end));
  b->work_total += work;
  b->power = end;
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &b->power_state[0]));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &b->power_state[1]));
  PetscFunctionReturn(0);
}

/* The vector of the ranks' particles (a repartition makes it again); the run's work stays */
PetscErrorCode ClothWorkReset(struct _ClothBlowup *b)
{
  PetscFunctionBegin;
  PetscCall(VecDestroy(&b->work_force));
  b->power_known = PETSC_FALSE;
  PetscFunctionReturn(0);
}
