/* `bdf2` and `hybrid_bdf2`: the second-order backward differentiation formula of Choi and Ko (2002),
   with variable steps. With omega = h / h_prev, a = (1 + omega)^2 / (1 + 2 omega),
   b = omega^2 / (1 + 2 omega) and gamma = h (1 + omega) / (1 + 2 omega) (at constant steps 4/3,
   1/3 and 2h/3),
     x' = x^ + gamma v',   M (v' - v^) = gamma f(x', v'),   x^ = a x - b x_prev, v^ = a v - b v_prev.
   That is a backward Euler step of size gamma from (x^, v^): the step is euler.c's, taken from
   there, so the split, the solve and its policy, the Newton iterations, contacts and colliders are
   those of `implicit` (every spring in the system) and `hybrid` (the paper's criterion, with gamma as
   its h).

   Where it is linearised matters for the order. euler.c's paper step linearises at its start, and
   there the explicit springs' forces are those of x^, an O(h) away from x': the explicit part would
   be first order and, undamped, unstable (growth 1 + O(h omega) per step). So the step is
   linearised at (x^ + gamma v*, v*), v* = v + omega (v - v_prev) the extrapolated velocity, O(h^2)
   from v': every force there is second-order accurate, and the explicit springs' part is stable on
   the oscillations the criterion leaves to it (about 1 - (h omega)^4 / 100 per step at
   h omega = 0.45, the criterion's bound for undamped springs).

   The first step (and the first after a restart without a history) is backward Euler. The local
   error estimate is C(omega) h^3 times the third derivative, C = (1 + omega)^2 / (6 omega (1 + 2
   omega)) (2/9 at constant steps), from the velocities' divided differences. */
#include "integrators.h"
#include "system/system.h"
#include "parallel/parallel.h"

typedef struct {
  ClothEuler euler;        /* first: ClothStep_EulerAt reads cloth->data as its own */
  Vec        Xprev, Vprev; /* the state before the current one */
  PetscReal  hprev;        /* the step from it (0: no history, the next step is backward Euler) */
  Vec        Xold, Vold;   /* the state before that, kept for the estimate and a rollback */
  PetscReal  hold;         /* the step from it */
  Vec        W;            /* v* - v^: where the step is linearised */
  PetscBool  by_euler;     /* the last step was backward Euler's: the first, or one that fell back */
} ClothBDF2;

static void Swap(Vec *a, Vec *b)
{
  Vec t = *a;

  *a = *b;
  *b = t;
}

static PetscErrorCode Step_BDF2(Cloth cloth, ClothStepReport *report)
{
  ClothBDF2      *bdf = (ClothBDF2 *)cloth->data;
  const PetscReal h = cloth->dt, t = cloth->time;

  PetscFunctionBegin;
  /* the current state becomes the previous one: the old previous one is kept in Xold, Vold */
  PetscCall(VecCopy(cloth->X, bdf->Xold));
  PetscCall(VecCopy(cloth->V, bdf->Vold));
  Swap(&bdf->Xold, &bdf->Xprev);
  Swap(&bdf->Vold, &bdf->Vprev);
  bdf->hold     = bdf->hprev;
  bdf->by_euler = (PetscBool)(bdf->hold == 0);
  if (bdf->by_euler) PetscCall(ClothStep_EulerAt(cloth, NULL, report)); /* no history: backward Euler, the paper's step */
  else {
    const PetscReal omega = h / bdf->hold, a = PetscSqr(1 + omega) / (1 + 2 * omega), b = PetscSqr(omega) / (1 + 2 * omega);
    PetscReal       start[2];
    PetscBool       gains = PETSC_FALSE;

    PetscCall(ClothComputeEnergiesAt(cloth, cloth->X, cloth->V, &start[0], &start[1]));
    /* W = v* - v^ = (1 + omega - a) v - (omega - b) v_old, then (x^, v^) in place of the state */
    PetscCall(VecAXPBYPCZ(bdf->W, 1 + omega - a, b - omega, 0, cloth->V, bdf->Vold));
    PetscCall(VecAXPBY(cloth->X, -b, a, bdf->Xold));
    PetscCall(VecAXPBY(cloth->V, -b, a, bdf->Vold));
    /* the forces are the end's, at its time too: a gusting wind read at the start made the
       formula first order (0.99 on the pendulum in a gusting wind) */
    cloth->time = t + h;
    cloth->dt   = h * (1 + omega) / (1 + 2 * omega);
    PetscCall(ClothStep_EulerAt(cloth, bdf->W, report));
    cloth->dt = h;
    PetscCall(ClothGhostUpdate(cloth, cloth->X));
    PetscCall(ClothStepGainsEnergy(cloth, cloth->X, cloth->V, start, &gains, NULL));
    cloth->time = t;
    if (gains) {
      ClothStepReport be;

      /* BDF2 is A-stable, but not energy-stable on stiff nonlinear springs: where its step gains
         energy the step is taken again as backward Euler from the start, which does not */
      PetscCall(PetscMemzero(&be, sizeof(be)));
      PetscCall(VecCopy(bdf->Xprev, cloth->X));
      PetscCall(VecCopy(bdf->Vprev, cloth->V)); /* the step's forces update the ghosts */
      cloth->blowup->end_power_known = PETSC_FALSE;
      PetscCall(ClothStep_EulerAt(cloth, NULL, &be));
      be.ksp_iterations += report->ksp_iterations;
      be.newton_iterations += report->newton_iterations;
      be.ksp_fallbacks += report->ksp_fallbacks;
      *report                      = be;
      report->integrator_fallbacks = 1;
      bdf->by_euler                = PETSC_TRUE;
    }
  }
  bdf->hprev = h;
  PetscFunctionReturn(0);
}

/* BDF2's local error is C(omega) h^3 times the third derivative: in position 2 C h^3 v[t', t, t_1]
   (the third derivative of x is the second of v), in velocity 6 C h^3 v[t', t, t_1, t_2], from the
   velocities' divided differences (0 without the velocities they need); backward Euler's after a
   step taken by it (without history, or fallen back) */
static PetscErrorCode Estimate_BDF2(Cloth cloth, Vec V0, const ClothPast *past, Vec Ex, Vec Ev, PetscInt *order)
{
  ClothBDF2      *bdf = (ClothBDF2 *)cloth->data;
  const PetscReal h   = cloth->dt;

  PetscFunctionBegin;
  if (bdf->by_euler || !past->n) {
    PetscCall(ClothEstimate_Euler(cloth, V0, past, Ex, Ev, order));
    PetscFunctionReturn(0);
  }
  {
    const PetscReal h1 = past->h[0], omega = h / h1, C = PetscSqr(1 + omega) / (6 * omega * (1 + 2 * omega)), h3 = h * h * h;
    /* v[t', t, t_1] = c0 v' + c1 v + c2 v_1 */
    const PetscReal c0 = 1 / (h * (h + h1)), c2 = 1 / (h1 * (h + h1)), c1 = -c0 - c2;

    PetscCall(VecAXPBYPCZ(Ex, 2 * C * h3 * c0, 2 * C * h3 * c1, 0, cloth->V, V0));
    PetscCall(VecAXPY(Ex, 2 * C * h3 * c2, past->v[0]));
    if (past->n > 1) {
      const PetscReal h2 = past->h[1];
      /* v[t, t_1, t_2] = d0 v + d1 v_1 + d2 v_2; the third difference is (v[t', t, t_1] - v[t, t_1, t_2]) / (h + h1 + h2) */
      const PetscReal d0 = 1 / (h1 * (h1 + h2)), d2 = 1 / (h2 * (h1 + h2)), d1 = -d0 - d2, s = 6 * C * h3 / (h + h1 + h2);

      PetscCall(VecAXPBYPCZ(Ev, s * c0, s * (c1 - d0), 0, cloth->V, V0));
      PetscCall(VecAXPBYPCZ(Ev, s * (c2 - d1), -s * d2, 1, past->v[0], past->v[1]));
    } else PetscCall(VecSet(Ev, 0));
  }
  *order = 2;
  PetscFunctionReturn(0);
}

static PetscErrorCode Rollback_BDF2(Cloth cloth)
{
  ClothBDF2 *bdf = (ClothBDF2 *)cloth->data;

  PetscFunctionBegin;
  Swap(&bdf->Xold, &bdf->Xprev);
  Swap(&bdf->Vold, &bdf->Vprev);
  bdf->hprev = bdf->hold;
  PetscFunctionReturn(0);
}

static PetscErrorCode History_BDF2(Cloth cloth, Vec *X, Vec *V, PetscReal **h)
{
  ClothBDF2 *bdf = (ClothBDF2 *)cloth->data;

  PetscFunctionBegin;
  *X = bdf->Xprev;
  *V = bdf->Vprev;
  *h = &bdf->hprev;
  PetscFunctionReturn(0);
}

static PetscErrorCode SetUp_BDF2(Cloth cloth)
{
  ClothBDF2 *bdf;

  PetscFunctionBegin;
  PetscCall(PetscNew(&bdf));
  PetscCall(ClothEulerSetUpData(cloth, &bdf->euler));
  PetscCall(VecDuplicate(cloth->X, &bdf->Xprev));
  PetscCall(VecDuplicate(cloth->V, &bdf->Vprev));
  PetscCall(VecDuplicate(cloth->X, &bdf->Xold));
  PetscCall(VecDuplicate(cloth->V, &bdf->Vold));
  PetscCall(VecDuplicate(cloth->V, &bdf->W));
  cloth->data = bdf;
  PetscFunctionReturn(0);
}

static PetscErrorCode Destroy_BDF2(Cloth cloth)
{
  ClothBDF2 *bdf = (ClothBDF2 *)cloth->data;

  PetscFunctionBegin;
  if (bdf) {
    PetscCall(ClothEulerDestroyData(&bdf->euler));
    PetscCall(VecDestroy(&bdf->Xprev));
    PetscCall(VecDestroy(&bdf->Vprev));
    PetscCall(VecDestroy(&bdf->Xold));
    PetscCall(VecDestroy(&bdf->Vold));
    PetscCall(VecDestroy(&bdf->W));
  }
  PetscCall(PetscFree(cloth->data));
  PetscFunctionReturn(0);
}

static void SetOps(Cloth cloth)
{
  cloth->ops->setup    = SetUp_BDF2;
  cloth->ops->step     = Step_BDF2;
  cloth->ops->estimate = Estimate_BDF2;
  cloth->ops->rollback = Rollback_BDF2;
  cloth->ops->history  = History_BDF2;
  cloth->ops->destroy  = Destroy_BDF2;
}

PetscErrorCode ClothCreate_BDF2(Cloth cloth)
{
  PetscFunctionBegin;
  SetOps(cloth);
  cloth->ops->split        = ClothSplit_Implicit;
  cloth->ops->configureksp = ClothConfigureKSP_Implicit;
  cloth->system->fallback  = PETSC_FALSE; /* as implicit's: a failed CG fails loudly */
  PetscFunctionReturn(0);
}

PetscErrorCode ClothCreate_HybridBDF2(Cloth cloth)
{
  PetscFunctionBegin;
  SetOps(cloth);
  cloth->ops->split        = ClothSplit_Hybrid;
  cloth->ops->configureksp = ClothConfigureKSP_Hybrid;
  cloth->system->fallback  = PETSC_TRUE; /* as hybrid's */
  PetscFunctionReturn(0);
}
