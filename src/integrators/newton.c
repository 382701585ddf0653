/* -hc_newton_its N: Newton iterations on the backward Euler step of the implicit rows,
     R(dv) = M dv - h f(x + h (v + dv), v + dv) = 0,
   after the paper's single linearisation (iteration 1, at the step's start). The paper's step
   linearises once; when a step moves particles by about their spacing, the start's Jacobian cannot
   see what the step does (a spring at its rest length has no stiffness across it, so ends moved d
   across it stretch it by sqrt(L^2 + d^2) - L unseen) and the step gains energy
   (docs/stability.md). Each further iteration relinearises at the iterate's end state and solves
   the same AIJ system for the next iterate, by the same KSP and flags.

   In the hybrid, only the implicit part moves to the end state: the residual's forces are those of
   the first linearisation's point (the step's start in the paper's step), with the implicit springs (and, on implicit particles, the effects that have a
   Jacobian) evaluated at the end state instead. Explicit particles keep their explicit update.
   Effects are evaluated at the step's start time, as the paper's step evaluates them. The Jacobian
   is the modified one (springs.c), so the convergence is linear where springs are compressed.

   A step is taken only if it lowers |R| (backtracking: halve it up to NEWTON_HALVINGS times);
   otherwise the iterations stop at the best iterate. They stop when |R| <= -hc_newton_rtol times
   the reference |h f| + |M v| over the implicit rows.

   The default (issue 16) iterates only where the paper's step needs it: the paper's step is kept
   when its residual is already below the tolerance, or when it gains no energy, that is when the
   total energy (kinetic + elastic + gravity) at its end state is at most the step's start energy
   plus the work done on the cloth in the step (wind, drag, moving pins: work.c). Backward Euler
   solved to convergence never gains energy; the paper's step gains it where the cloth moves by
   about its spacing in a step (docs/stability.md, finding 5), and only there do the iterations
   run. -hc_newton_energy false iterates whenever the residual is above the tolerance. */
#include "integrators.h"
#include "split/split.h"
#include "system/system.h"
#include "contact/contact.h"
#include "parallel/parallel.h"

#define NEWTON_HALVINGS    8
#define NEWTON_ITS_DEFAULT 20

struct _ClothNewton {
  PetscInt  max_its; /* -hc_newton_its: linearisations per step, 1 the paper's */
  PetscReal rtol;    /* -hc_newton_rtol */
  PetscBool energy;  /* -hc_newton_energy: keep the paper's step when it gains no energy */
  Vec       fi0;     /* the implicit part of the forces at the step's start */
  Vec       fk;      /* the residual's forces at the iterate's end state */
  Vec       prev;    /* the last accepted iterate */
  Vec       Xs, Vs;  /* the iterate's end state */
  Vec       Fs;      /* the implicit part of the forces there */
};

PetscErrorCode ClothNewtonCreate(struct _ClothNewton **newton)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(newton));
  (*newton)->max_its = NEWTON_ITS_DEFAULT;
  (*newton)->rtol    = 1e-4;
  (*newton)->energy  = PETSC_TRUE;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothNewtonSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm             comm   = PetscObjectComm((PetscObject)cloth);
  struct _ClothNewton *newton = cloth->newton;

  PetscFunctionBegin;
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_newton_its",
                            "Linearisations of each implicit step at most: 1 is the paper's semi-implicit step; more are Newton iterations on backward Euler, "
                            "run where the paper's step gains energy (docs/stability.md)",
                            1, &newton->max_its, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_newton_rtol",
                             "Newton iterations stop when the backward Euler residual is below this fraction of |h f| + |M v|", CLOTH_NONNEGATIVE,
                             &newton->rtol, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_newton_energy",
                             "Keep the paper's linearised step when it gains no energy beyond the work done on the cloth (false: iterate whenever the "
                             "residual is above -hc_newton_rtol)",
                             &newton->energy, NULL));
  PetscFunctionReturn(0);
}

/* What -hc_view says of the implicit step */
PetscErrorCode ClothNewtonView(Cloth cloth, char text[], size_t len)
{
  struct _ClothNewton *newton = cloth->newton;

  PetscFunctionBegin;
  if (newton->max_its > 1)
    PetscCall(PetscSNPrintf(text, len, "the paper's linearisation, then Newton iterations on backward Euler%s, at most %" PetscInt_FMT ", rtol %g",
                            newton->energy ? " where it gains energy" : "", newton->max_its, (double)newton->rtol));
  else PetscCall(PetscStrncpy(text, "one linearisation (the paper's)", len));
  PetscFunctionReturn(0);
}

/* The iterations' vectors (made again at the next step that iterates); the options stay */
PetscErrorCode ClothNewtonReset(struct _ClothNewton *newton)
{
  PetscFunctionBegin;
  PetscCall(VecDestroy(&newton->fi0));
  PetscCall(VecDestroy(&newton->fk));
  PetscCall(VecDestroy(&newton->prev));
  PetscCall(VecDestroy(&newton->Xs));
  PetscCall(VecDestroy(&newton->Vs));
  PetscCall(VecDestroy(&newton->Fs));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothNewtonDestroy(struct _ClothNewton **newton)
{
  PetscFunctionBegin;
  if (!*newton) PetscFunctionReturn(0);
  PetscCall(ClothNewtonReset(*newton));
  PetscCall(PetscFree(*newton));
  PetscFunctionReturn(0);
}

/* The end state of the iterate DV, and the forces of the residual there, into Fk; |R| over the rows */
static PetscErrorCode Residual(Cloth cloth, Vec DV, PetscReal *rnorm)
{
  struct _ClothNewton *newton = cloth->newton;
  const PetscReal      h      = cloth->dt;
  const PetscScalar   *dv, *fk;
  PetscReal            local = 0;

  PetscFunctionBegin;
  PetscCall(VecWAXPY(newton->Vs, 1.0, DV, cloth->V));
  PetscCall(VecWAXPY(newton->Xs, h, newton->Vs, cloth->X));
  PetscCall(ClothComputeImplicitForces(cloth, newton->Xs, newton->Vs, newton->Fs));
  PetscCall(VecWAXPY(newton->fk, -1.0, newton->fi0, cloth->F));
  PetscCall(VecAXPY(newton->fk, 1.0, newton->Fs));

  PetscCall(VecGetArrayRead(DV, &dv));
  PetscCall(VecGetArrayRead(newton->fk, &fk));
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    PetscReal r[3];

    if (cloth->split->row[l] < 0) continue;
    for (PetscInt c = 0; c < 3; c++) r[c] = cloth->mass[l] * dv[3 * l + c] - h * fk[3 * l + c];
    /* along a contact's normal dv is prescribed: the residual there is the contact's force */
    ClothContactProject(cloth, l, r);
    local += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  }
  PetscCall(VecRestoreArrayRead(newton->fk, &fk));
  PetscCall(VecRestoreArrayRead(DV, &dv));
  PetscCallMPI(MPIU_Allreduce(&local, rnorm, 1, MPIU_REAL, MPIU_SUM, PetscObjectComm((PetscObject)cloth)));
  *rnorm = PetscSqrtReal(*rnorm);
  PetscFunctionReturn(0);
}

/* |h f| + |M v| over the rows, at the step's start: the scale of the residual */
static PetscErrorCode Reference(Cloth cloth, PetscReal *ref)
{
  const PetscScalar *f, *v;
  PetscReal          local[2] = {0, 0}, global[2];

  PetscFunctionBegin;
  PetscCall(VecGetArrayRead(cloth->F, &f));
  PetscCall(VecGetArrayRead(cloth->V, &v));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->split->row[l] >= 0)
      for (PetscInt c = 0; c < 3; c++) {
        local[0] += PetscSqr(cloth->dt * f[3 * l + c]);
        local[1] += PetscSqr(cloth->mass[l] * v[3 * l + c]);
      }
  PetscCall(VecRestoreArrayRead(cloth->V, &v));
  PetscCall(VecRestoreArrayRead(cloth->F, &f));
  PetscCallMPI(MPIU_Allreduce(local, global, 2, MPIU_REAL, MPIU_SUM, PetscObjectComm((PetscObject)cloth)));
  *ref = PetscSqrtReal(global[0]) + PetscSqrtReal(global[1]);
  PetscFunctionReturn(0);
}

/* Whether the step from the start's energy (k0, p0) to the iterate's end state (Xs, Vs: Residual's
   or EndState's) gains no energy beyond the work done on the cloth in it */
static PetscErrorCode GainsNoEnergy(Cloth cloth, const PetscReal start[2], PetscBool *none)
{
  struct _ClothBlowup *b = cloth->blowup;
  PetscReal            end;
  PetscBool            gains;

  PetscFunctionBegin;
  PetscCall(ClothStepGainsEnergy(cloth, cloth->newton->Xs, cloth->newton->Vs, start, &gains, &end));
  *none              = (PetscBool)!gains;
  /* kept, this is the step's end state unless a collider moves it: its power is the next step's start's */
  b->end_power       = end;
  b->end_power_known = *none;
  PetscFunctionReturn(0);
}

/* The end state (Xs, Vs) of the iterate DV, with its ghosts */
static PetscErrorCode EndState(Cloth cloth, Vec DV)
{
  struct _ClothNewton *newton = cloth->newton;

  PetscFunctionBegin;
  PetscCall(VecWAXPY(newton->Vs, 1.0, DV, cloth->V));
  PetscCall(VecWAXPY(newton->Xs, cloth->dt, newton->Vs, cloth->X));
  PetscCall(ClothGhostUpdate(cloth, newton->Xs));
  PetscCall(ClothGhostUpdate(cloth, newton->Vs));
  PetscFunctionReturn(0);
}

/* DV: the first linearisation's solution on entry, the last accepted iterate on exit. (Xl, Vl): the
   state it was linearised at, where the explicit springs' forces in cloth->F were evaluated (the
   step's start for the paper's step; bdf2.c's point otherwise) */
PetscErrorCode ClothNewtonIterate(Cloth cloth, Vec Xl, Vec Vl, Vec DV, ClothNewtonReport *report)
{
  struct _ClothNewton *newton = cloth->newton;
  PetscReal            rnorm, ref = 0, trial, start[2] = {0, 0};
  PetscInt             its  = 1;
  PetscBool            kept = PETSC_FALSE;

  PetscFunctionBegin;
  PetscCall(PetscMemzero(report, sizeof(*report)));
  report->iterations = 1;
  if (newton->max_its < 2) PetscFunctionReturn(0);
  PetscCall(PetscLogEventBegin(CLOTH_Newton, cloth, 0, 0, 0));
  if (!newton->fi0) {
    PetscCall(VecDuplicate(cloth->F, &newton->fi0));
    PetscCall(VecDuplicate(cloth->F, &newton->fk));
    PetscCall(VecDuplicate(cloth->F, &newton->prev));
    PetscCall(VecDuplicate(cloth->X, &newton->Xs));
    PetscCall(VecDuplicate(cloth->X, &newton->Vs));
    PetscCall(VecDuplicate(cloth->F, &newton->Fs));
  }
  /* the paper's step stands where it gains no energy; its residual is then not measured (0) */
  if (newton->energy) {
    PetscCall(ClothComputeEnergiesAt(cloth, cloth->X, cloth->V, &start[0], &start[1])); /* the same for every iterate */
    PetscCall(EndState(cloth, DV));
    PetscCall(GainsNoEnergy(cloth, start, &kept));
  }
  if (kept) {
    PetscCall(PetscLogEventEnd(CLOTH_Newton, cloth, 0, 0, 0));
    PetscFunctionReturn(0);
  }
  PetscCall(ClothComputeImplicitForces(cloth, Xl, Vl, newton->fi0));
  PetscCall(Reference(cloth, &ref));
  PetscCall(Residual(cloth, DV, &rnorm));
  while (its < newton->max_its && rnorm > newton->rtol * ref) {
    PetscReal alpha    = 1;
    PetscBool accepted = PETSC_FALSE;

    /* the next iterate: the system linearised at this one's end state (Xs, Vs, forces in newton_fk) */
    PetscCall(VecCopy(DV, newton->prev));
    PetscCall(ClothGhostUpdate(cloth, newton->prev));
    {
      ClothSolveReport solve;

      PetscCall(ClothSystemSolveAt(cloth, newton->Xs, newton->Vs, newton->fk, newton->prev, PETSC_TRUE, DV, &solve));
      report->ksp_iterations += solve.iterations;
      report->fallbacks += solve.fallbacks;
      report->reason       = solve.reason;
      report->ksp_residual = solve.residual;
    }
    its++;
    /* try prev + alpha (solution - prev), alpha = 1, 1/2, ...: DV holds alpha times the correction between trials */
    PetscCall(VecAXPY(DV, -1.0, newton->prev));
    for (PetscInt k = 0; k <= NEWTON_HALVINGS && !accepted; k++, alpha /= 2) {
      PetscCall(VecAXPY(DV, 1.0, newton->prev)); /* prev + alpha * correction */
      PetscCall(Residual(cloth, DV, &trial));
      if (trial < (1 - 1e-4 * alpha) * rnorm) accepted = PETSC_TRUE;
      else {
        PetscCall(VecAXPY(DV, -1.0, newton->prev));
        PetscCall(VecScale(DV, 0.5));
      }
    }
    if (!accepted) {
      /* no step along this direction lowers |R|: stay at the last iterate */
      PetscCall(VecCopy(newton->prev, DV));
      break;
    }
    rnorm = trial;
    if (newton->energy) {
      PetscBool none; /* an iterate that gains no energy ends them too: stability is the point, not the residual */

      PetscCall(GainsNoEnergy(cloth, start, &none)); /* at Residual's end state of DV */
      if (none) break;
    }
  }
  report->iterations = its;
  report->residual   = ref > 0 ? rnorm / ref : rnorm;
  PetscCall(PetscLogEventEnd(CLOTH_Newton, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}
