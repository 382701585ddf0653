/* Blow-up detection. After every step the state must be finite, and two energies must stay below
   their bounds, both in units of the cloth's energy scale S: what it holds at the start (its
   kinetic and elastic energy) plus what it could gain by falling its own size, m_total 9.81 L, L
   the diagonal of its initial bounding box, plus, when its pins move at u, the kinetic energy of
   the whole cloth swinging at 2u behind them, 2 m_total |u|^2 (without it a cloth dragged at
   10 m/s was stopped as a blow-up, tests/test_stability.py):
   - the kinetic energy, below -hc_blowup_factor (10) S;
   - the total energy (kinetic + elastic + gravity), at most -hc_blowup_energy_factor (1) S above
     the initial energy plus the work done on the cloth from outside its energy (wind, drag, moving
     pins: work.c). Backward Euler solved to convergence never gains energy; a step that makes
     energy out of nothing does, even while the cloth hardly moves (stiff springs over-stretched by
     a linearised step, tests/test_blowup_energy.py).
   A run that breaks either stops with the step, what was measured and what it points to: for an
   integrator without a system whose largest kappa is above the threshold, the step; else the
   effects' forces, when the work they do over a tenth of the cloth's size (measured at the start)
   is above the bound (gravity's over the whole size is inside the scale); else, without a system,
   neither; else the linearised step. The output keeps every step before it, marked incomplete.
   The start is checked first, so that no step is blamed for its input: the initial state must be
   finite and no free particle may start inside a collider. */
#include "integrators.h"
#include "split/split.h"
#include "parallel/parallel.h"
#include "effects/effect.h"

PetscErrorCode ClothBlowupCreate(struct _ClothBlowup **blowup)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(blowup));
  (*blowup)->factor        = 10;
  (*blowup)->energy_factor = 1;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothBlowupSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(ClothOptionsReal(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_blowup_factor",
                             "Stop when the kinetic energy exceeds this many times the cloth's energy scale (docs/options.md)", CLOTH_POSITIVE,
                             &cloth->blowup->factor, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_blowup_energy_factor",
                             "Stop when the total energy rises more than this many times the cloth's energy scale above the initial energy and the "
                             "work done on the cloth (docs/options.md)",
                             CLOTH_POSITIVE, &cloth->blowup->energy_factor, NULL));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothBlowupDestroy(struct _ClothBlowup **blowup)
{
  PetscFunctionBegin;
  if (*blowup) PetscCall(ClothWorkReset(*blowup));
  PetscCall(PetscFree(*blowup));
  PetscFunctionReturn(0);
}

/* The initial state's non-finite particles: how many, and the first's input index (on every rank) */
static PetscErrorCode NonFinite(Cloth cloth, PetscInt *count, PetscInt *first)
{
  MPI_Comm           comm    = PetscObjectComm((PetscObject)cloth);
  PetscInt           mine[2] = {0, PETSC_MAX_INT};
  const PetscScalar *x, *v;

  PetscFunctionBegin;
  PetscCall(VecGetArrayRead(cloth->X, &x));
  PetscCall(VecGetArrayRead(cloth->V, &v));
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    PetscBool bad = PETSC_FALSE;

    for (PetscInt c = 0; c < 3; c++) bad = (PetscBool)(bad || PetscIsInfOrNanScalar(x[3 * l + c]) || PetscIsInfOrNanScalar(v[3 * l + c]));
    if (bad) {
      mine[0]++;
      mine[1] = PetscMin(mine[1], cloth->layout.input_of_global[l]);
    }
  }
  PetscCall(VecRestoreArrayRead(cloth->V, &v));
  PetscCall(VecRestoreArrayRead(cloth->X, &x));
  PetscCall(MPIU_Allreduce(&mine[0], count, 1, MPIU_INT, MPI_SUM, comm));
  PetscCall(MPIU_Allreduce(&mine[1], first, 1, MPIU_INT, MPI_MIN, comm));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothBlowupSetUp(Cloth cloth)
{
  MPI_Comm           comm = PetscObjectComm((PetscObject)cloth);
  const PetscScalar *x;
  PetscReal          local[7] = {0, PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL, -PETSC_MAX_REAL, -PETSC_MAX_REAL, -PETSC_MAX_REAL}, mass, lo[3], hi[3], L;
  PetscInt           bad, first;
  const char        *name;

  PetscFunctionBegin;
  /* the input, before any step can be blamed for it */
  PetscCall(NonFinite(cloth, &bad, &first));
  PetscCheck(!bad, comm, PETSC_ERR_USER_INPUT,
             "The initial state is not finite: %" PetscInt_FMT " particles have a NaN or infinite position or velocity (the first: particle %" PetscInt_FMT
             "); give finite positions and velocities (ClothGetPositions/ClothGetVelocities, Cloth.positions in Python)",
             bad, first);
  PetscCall(ClothEffectsCheckStart(cloth));
  PetscCall(VecGetArrayRead(cloth->X, &x));
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    local[0] += cloth->mass[l];
    for (PetscInt c = 0; c < 3; c++) {
      local[1 + c] = PetscMin(local[1 + c], x[3 * l + c]);
      local[4 + c] = PetscMax(local[4 + c], x[3 * l + c]);
    }
  }
  PetscCall(VecRestoreArrayRead(cloth->X, &x));
  PetscCall(MPIU_Allreduce(&local[0], &mass, 1, MPIU_REAL, MPIU_SUM, comm));
  PetscCall(MPIU_Allreduce(&local[1], lo, 3, MPIU_REAL, MPIU_MIN, comm));
  PetscCall(MPIU_Allreduce(&local[4], hi, 3, MPIU_REAL, MPIU_MAX, comm));
  L                             = PetscSqrtReal(PetscSqr(hi[0] - lo[0]) + PetscSqr(hi[1] - lo[1]) + PetscSqr(hi[2] - lo[2]));
  cloth->blowup->size           = L;
  cloth->blowup->energy_scale   = mass * 9.81 * L + cloth->stats.kinetic_energy + PetscAbsReal(cloth->stats.potential_energy);
  cloth->blowup->initial_energy = cloth->stats.kinetic_energy + cloth->stats.potential_energy;
  cloth->blowup->work_total     = 0;
  /* in the pins' frame the cloth starts at -u, so in ours it can move at up to about 2u */
  PetscCall(ClothPinMotionSetUp(cloth));
  if (cloth->layout.npinned_global && cloth->pins.motion == CLOTH_PIN_LINEAR)
    cloth->blowup->energy_scale += 2 * mass * (PetscSqr(cloth->pins.velocity[0]) + PetscSqr(cloth->pins.velocity[1]) + PetscSqr(cloth->pins.velocity[2]));
  else if (cloth->layout.npinned_global) cloth->blowup->energy_scale += 2 * mass * PetscSqr(ClothPinsSpeed(cloth)); /* u plus the fastest pin's turning */
  /* the work the effects' forces at the start would do over the cloth's size: gravity's is
     m_total 9.81 L, inside the scale; one far above the bound (a 1e4 m/s wind) explains a blow-up
     by itself */
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothGhostUpdate(cloth, cloth->V));
  PetscCall(ClothEffectsForceTotals(cloth, &cloth->blowup->external_work[0], &cloth->blowup->external_work[1], &name));
  cloth->blowup->external_work[0] *= L;
  cloth->blowup->external_work[1] *= L;
  PetscCall(PetscStrncpy(cloth->blowup->external_effect, name ? name : "", sizeof(cloth->blowup->external_effect)));
  PetscFunctionReturn(0);
}

/* The particle with the largest kappa, as (kappa, input index, k, kd, m) on every rank */
static PetscErrorCode WorstParticle(Cloth cloth, PetscReal worst[5])
{
  const PetscInt nl = cloth->nlocal;
  PetscReal     *kmax, *kdmax, mine[5] = {-1, -1, 0, 0, 0}, *all;
  PetscMPIInt    size;

  PetscFunctionBegin;
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(PetscMalloc2(CLOTH_NUM_FAMILIES * nl, &kmax, CLOTH_NUM_FAMILIES * nl, &kdmax));
  PetscCall(ClothFamilyStiffness(cloth, kmax, kdmax));
  for (PetscInt l = 0; l < nl; l++) {
    if (cloth->pinned[l]) continue;
    for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++) {
      const PetscReal k = kmax[CLOTH_NUM_FAMILIES * l + f], kd = kdmax[CLOTH_NUM_FAMILIES * l + f],
                      kappa = (cloth->dt / cloth->mass[l]) * (k * cloth->dt + 2 * kd);

      if (kappa > mine[0]) {
        mine[0] = kappa;
        mine[1] = cloth->layout.input_of_global[l];
        mine[2] = k;
        mine[3] = kd;
        mine[4] = cloth->mass[l];
      }
    }
  }
  PetscCall(PetscFree2(kmax, kdmax));
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)cloth), &size));
  PetscCall(PetscMalloc1(5 * size, &all));
  PetscCallMPI(MPI_Allgather(mine, 5, MPIU_REAL, all, 5, MPIU_REAL, PetscObjectComm((PetscObject)cloth)));
  for (PetscInt c = 0; c < 5; c++) worst[c] = all[c];
  for (PetscMPIInt r = 1; r < size; r++)
    if (all[5 * r] > worst[0])
      for (PetscInt c = 0; c < 5; c++) worst[c] = all[5 * r + c];
  PetscCall(PetscFree(all));
  PetscFunctionReturn(0);
}

/* Whether a state of these energies passes the check: finite, the kinetic energy within its bound
   and the total within the initial energy, the work done and its margin */
PetscBool ClothBlowupWithin(Cloth cloth, PetscReal kinetic, PetscReal potential)
{
  struct _ClothBlowup *b = cloth->blowup;

  return (PetscBool)(!PetscIsInfOrNanReal(kinetic + potential) && kinetic <= b->factor * b->energy_scale &&
                     kinetic + potential <= b->initial_energy + b->work_total + b->energy_factor * b->energy_scale);
}

PetscErrorCode ClothBlowupCheck(Cloth cloth)
{
  const ClothStats    *s      = &cloth->stats;
  const PetscBool      finite = (PetscBool)!PetscIsInfOrNanReal(s->kinetic_energy + s->potential_energy);
  struct _ClothBlowup *b      = cloth->blowup;
  const PetscReal      bound = b->factor * b->energy_scale, threshold = cloth->split->threshold;
  const PetscReal      energy = s->kinetic_energy + s->potential_energy;
  const char          *type   = ((PetscObject)cloth)->type_name;
  PetscReal            worst[5];
  char                 what[512], cause[768];

  PetscFunctionBegin;
  if (ClothBlowupWithin(cloth, s->kinetic_energy, s->potential_energy)) PetscFunctionReturn(0);
  if (finite && s->kinetic_energy <= bound) {
    PetscBool help; /* -help names every effect and skips the start's check of the colliders: their pushing out is no blow-up */

    PetscCall(PetscOptionsHasHelp(NULL, &help));
    if (help) PetscFunctionReturn(0);
  }
  PetscCall(WorstParticle(cloth, worst));
  if (finite && s->kinetic_energy > bound)
    PetscCall(PetscSNPrintf(what, sizeof(what), "the kinetic energy %g J is above the bound %g J (-hc_blowup_factor %g)", (double)s->kinetic_energy,
                            (double)bound, (double)b->factor));
  else if (finite)
    PetscCall(
      PetscSNPrintf(what, sizeof(what),
                    "the total energy (kinetic + elastic + gravity) rose to %g J from %g J at the start, more than the %g J done on the cloth from outside "
                    "(wind, drag, moving pins) and %g times the energy scale %g J (-hc_blowup_energy_factor) can explain; the kinetic energy is %g J",
                    (double)energy, (double)b->initial_energy, (double)b->work_total, (double)b->energy_factor, (double)b->energy_scale,
                    (double)s->kinetic_energy));
  else {
    PetscInt bad, first;

    PetscCall(NonFinite(cloth, &bad, &first));
    if (bad)
      PetscCall(PetscSNPrintf(what, sizeof(what), "the state is no longer finite (%" PetscInt_FMT " particles, the first %" PetscInt_FMT ")", bad, first));
    else PetscCall(PetscSNPrintf(what, sizeof(what), "the energy is no longer finite (the positions and velocities are, but so large that it overflows)"));
  }
  if (!ClothHasSystem(cloth) && worst[0] > threshold) {
    /* the step at which that particle's kappa = (h/m)(k h + 2 kd) meets the threshold */
    const PetscReal k = worst[2], kd = worst[3], m = worst[4],
                    hmax = k > 0 ? (-2 * kd + PetscSqrtReal(4 * kd * kd + 4 * k * threshold * m)) / (2 * k) : threshold * m / (2 * kd);

    PetscCall(
      PetscSNPrintf(cause, sizeof(cause),
                    "kappa = %.3g at particle %d with %s integration (its k = %g, kd = %g, m = %g); lower -hc_dt below %.3g, where kappa = %g, or use -hc_integrator hybrid",
                    (double)worst[0], (int)worst[1], type, (double)k, (double)kd, (double)m, (double)hmax, (double)threshold));
  } else if (b->external_work[0] > 10 * bound) {
    /* the forces alone cross the bound while moving the cloth a tenth of its size: the input, not the step */
    PetscCall(
      PetscSNPrintf(cause, sizeof(cause),
                    "At the start the effects' forces would do %g J of work over the cloth's size, more than 10 times the bound (%s alone %g J): the input is the "
                    "likely cause, not -hc_dt; check the -hc_%s_ options (or raise -hc_blowup_factor if such motion is meant)",
                    (double)b->external_work[0], b->external_effect, (double)b->external_work[1], b->external_effect));
  } else if (!ClothHasSystem(cloth)) {
    PetscCall(PetscSNPrintf(cause, sizeof(cause),
                            "The largest kappa is %.3g (particle %d), below %g, where %s integration is stable, and the effects' forces would do only %g J "
                            "of work over the cloth's size: neither -hc_dt nor the forces explain it; look at the initial state (-hc_initial_stretch, "
                            "-hc_pin_velocity, how near the colliders the cloth starts)",
                            (double)worst[0], (int)worst[1], (double)threshold, type, (double)b->external_work[0]));
  } else {
    PetscCall(PetscSNPrintf(cause, sizeof(cause),
                            "the largest kappa is %.3g, at particle %d, and the effects' forces would do only %g J of work over the cloth's size; with %s "
                            "integration the linearised step is the likely cause: lower -hc_dt (or iterate it, -hc_newton_its)",
                            (double)worst[0], (int)worst[1], (double)b->external_work[0], type));
  }
  SETERRQ(PetscObjectComm((PetscObject)cloth), PETSC_ERR_FP, "Step %" PetscInt_FMT " (t = %g): %s. %s", cloth->step, (double)cloth->time, what, cause);
}
