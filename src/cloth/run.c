/* The run: a step of the integrator's type, the run loop with its output, checkpoints, monitor and
   progress line, and the warning for options nobody read */
#include "cloth.h"
#include "parallel/parallel.h"
#include "split/split.h"
#include "contact/contact.h"
#include "integrators/integrators.h"
#include "effects/effect.h"
#include "io/io.h"

/* A state changed before the first step (through ClothGetPositions/ClothGetVelocities, as Python
   does) is the run's initial state: its energies go into the output's initial attributes and the
   blow-up detection's scale, as the state at set-up's did */
static PetscErrorCode InitialStateChanged(Cloth cloth)
{
  PetscObjectState x, v;

  PetscFunctionBegin;
  if (cloth->step || cloth->run.restart[0]) PetscFunctionReturn(0);
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &x));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &v));
  if (x != cloth->blowup->initial_state[0] || v != cloth->blowup->initial_state[1]) PetscCall(ClothInitialEnergies(cloth));
  PetscFunctionReturn(0);
}

/* The fewest and the most implicit particles a rank owns this step: the solve's balance */
static PetscErrorCode ImplicitRowsPerRank(Cloth cloth)
{
  PetscInt mine[2] = {0, 0}, all[2];

  PetscFunctionBegin;
  if (ClothHasSystem(cloth)) {
    mine[0] = cloth->split->nimplicit_local;
    mine[1] = -mine[0];
  }
  PetscCallMPI(MPIU_Allreduce(mine, all, 2, MPIU_INT, MPI_MAX, PetscObjectComm((PetscObject)cloth)));
  cloth->stats.implicit_rows_max = all[0];
  cloth->stats.implicit_rows_min = -all[1];
  PetscFunctionReturn(0);
}

/*@
  ClothStep - advances the cloth by one time step of the chosen integrator and fills its stats
@*/
PetscErrorCode ClothStep(Cloth cloth)
{
  PetscLogDouble t0, t1;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(ClothSetUp(cloth));
  PetscCall(InitialStateChanged(cloth));
  PetscCall(PetscTime(&t0));
  PetscCall(PetscLogEventBegin(CLOTH_Step, cloth, 0, 0, 0));
  {
    ClothStepReport report;

    PetscCall(PetscMemzero(&report, sizeof(report)));
    PetscCall(ClothAdaptStep(cloth, &report)); /* one step of -hc_dt, or -hc_adapt_tol's substeps to its end */
    /* only here are the run's stats written */
    cloth->stats.implicit_particles   = report.implicit_particles;
    cloth->stats.subregions           = report.subregions;
    cloth->stats.largest_subregion    = report.largest_subregion;
    cloth->stats.crossing_subregions  = report.crossing_subregions;
    cloth->stats.subregions_rank_min  = report.subregions_rank_min;
    cloth->stats.subregions_rank_max  = report.subregions_rank_max;
    cloth->stats.ksp_iterations       = report.ksp_iterations;
    cloth->stats.ksp_residual         = report.ksp_residual;
    cloth->stats.ksp_reason           = report.ksp_reason;
    cloth->stats.newton_iterations    = report.newton_iterations;
    cloth->stats.newton_residual      = report.newton_residual;
    cloth->stats.contacts             = report.contacts;
    cloth->stats.ksp_fallbacks        = report.ksp_fallbacks;
    cloth->stats.solver               = report.solver;
    cloth->stats.solver_estimate      = report.solver_estimate;
    cloth->stats.stiff_subregions     = report.stiff_subregions;
    cloth->stats.substeps             = report.substeps;
    cloth->stats.rejected_substeps    = report.rejected_substeps;
    cloth->stats.integrator_fallbacks = report.integrator_fallbacks;
    cloth->stats.self_contacts        = report.self_contacts;
    cloth->stats.self_impacts         = report.self_impacts;
    cloth->stats.self_frozen          = report.self_frozen;
    cloth->stats.dt_min               = report.dt_min;
    cloth->stats.dt_max               = report.dt_max;
    cloth->stats.error_estimate       = report.error_estimate;
    cloth->stats.kinetic_energy       = report.energies[0];
    cloth->stats.potential_energy     = report.energies[1];
    PetscCall(ImplicitRowsPerRank(cloth));
  }
  cloth->step++;
  cloth->time                = cloth->step * cloth->dt;
  cloth->stats.external_work = cloth->blowup->work_total;
  PetscCall(PetscLogEventEnd(CLOTH_Step, cloth, 0, 0, 0));
  PetscCall(PetscTime(&t1));
  cloth->stats.step         = cloth->step;
  cloth->stats.time         = cloth->time;
  cloth->stats.wall_seconds = t1 - t0;
  PetscCall(ClothBlowupCheck(cloth));
  PetscCall(ClothRebalance(cloth, &cloth->stats.rebalance_seconds)); /* -hc_rebalance */
  PetscFunctionReturn(0);
}

/* Options given but never read, after the first step (by then every solver has read its own); a
   cloth with an options prefix answers for the options under it only (the others are other cloths') */
static PetscErrorCode WarnUnusedOptions(Cloth cloth)
{
  const char *prefix = ((PetscObject)cloth)->prefix;
  PetscInt    n;
  char      **names, **values;

  PetscFunctionBegin;
  PetscCall(PetscOptionsLeftGet(NULL, &n, &names, &values));
  for (PetscInt i = 0; i < n; i++) {
    PetscBool finalize_only, mine = PETSC_TRUE;

    /* (PETSc 3.18's PetscStrbeginswith looks for the last occurrence: "p_" is not found at the start of "p_ksp_max_it") */
    if (prefix && prefix[0]) mine = (PetscBool)!strncmp(names[i], prefix, strlen(prefix));
    /* read only at PetscFinalize */
    PetscCall(PetscStrInList(names[i], "options_left,malloc_dump,malloc_debug,objects_dump,memory_view,log_view,log_view_memory", ',', &finalize_only));
    if (mine && !finalize_only)
      PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "WARNING: option -%s%s%s was set but never used: misspelled, or not for this scene?\n",
                            names[i], values[i] ? " " : "", values[i] ? values[i] : ""));
  }
  PetscCall(PetscOptionsLeftRestore(NULL, &n, &names, &values));
  PetscFunctionReturn(0);
}

/* `first`: the step this run started from (not 0 after -hc_restart), for the time left */
static PetscErrorCode Monitor(Cloth cloth, PetscLogDouble start, PetscInt first)
{
  const ClothStats *s = &cloth->stats;
  PetscLogDouble    now;
  PetscReal         elapsed, left;
  const PetscInt    nfree = cloth->layout.np_global - cloth->layout.npinned_global;

  PetscFunctionBegin;
  PetscCall(PetscTime(&now));
  elapsed = now - start;
  left    = elapsed / (cloth->step - first) * (cloth->steps - cloth->step);
  PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth),
                        "%6" PetscInt_FMT " t %.4f E %.6e (K %.3e U %.6e) implicit %" PetscInt_FMT " (%.1f%%) subregions %" PetscInt_FMT
                        " (largest %" PetscInt_FMT ", %" PetscInt_FMT " across ranks) KSP %" PetscInt_FMT " %s res %.2e | %.1f s, %.1f s left\n",
                        s->step, (double)s->time, (double)(s->kinetic_energy + s->potential_energy), (double)s->kinetic_energy, (double)s->potential_energy,
                        s->implicit_particles, 100.0 * s->implicit_particles / PetscMax(1, nfree), s->subregions, s->largest_subregion, s->crossing_subregions,
                        s->ksp_iterations, s->ksp_reason ? KSPConvergedReasons[s->ksp_reason] : "-", (double)s->ksp_residual, elapsed, left));
  PetscFunctionReturn(0);
}

static PetscErrorCode RunSteps(Cloth cloth)
{
  PetscLogDouble start, last = 0, now;
  PetscMPIInt    rank;
  PetscBool      tty;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)cloth), &rank));
  tty = (PetscBool)(!rank && cloth->run.progress && !cloth->run.monitor);
  PetscCall(PetscTime(&start));
  for (PetscInt first = cloth->step, k = first; k < cloth->steps; k++) {
    if (k == first) PetscCall(PetscLogStagePush(CLOTH_StageFirst));
    else if (k == first + 1) PetscCall(PetscLogStagePush(CLOTH_StageSteps));
    PetscCall(ClothStep(cloth));
    if (!cloth->warned_options) {
      PetscCall(WarnUnusedOptions(cloth));
      cloth->warned_options = PETSC_TRUE;
    }
    if (cloth->out) PetscCall(ClothOutputStats(cloth));
    if (cloth->step % cloth->run.output_every == 0 || cloth->step == cloth->steps) {
      if (cloth->out) PetscCall(ClothOutputStep(cloth));
      if (cloth->run.monitor) PetscCall(Monitor(cloth, start, first));
    }
    /* after the output step: the output file then holds every step the checkpoint has seen */
    if (cloth->run.checkpoint[0] && (cloth->step % cloth->run.checkpoint_every == 0 || cloth->step == cloth->steps)) PetscCall(ClothCheckpointWrite(cloth));
    PetscCall(PetscTime(&now));
    if (tty && (now - last > 0.5 || cloth->step == cloth->steps)) {
      const PetscReal left = (now - start) / (cloth->step - first) * (cloth->steps - cloth->step);

      printf("\rstep %" PetscInt_FMT "/%" PetscInt_FMT "  t %.3f  %.0f s elapsed, %.0f s left   ", cloth->step, cloth->steps, (double)cloth->time, now - start,
             (double)left);
      if (cloth->step == cloth->steps) printf("\n");
      fflush(stdout);
      last = now;
    }
    if (k == first || k == cloth->steps - 1) PetscCall(PetscLogStagePop());
  }
  PetscFunctionReturn(0);
}

/*@
  ClothRun - runs -hc_steps steps, writing output every -hc_output_every steps. The output file
  is marked complete only when the run ends well. A run that fails leaves the file as it was after
  its last output step (flushed, marked incomplete): closing it here would be collective HDF5 work
  while PETSc's error handler may be holding the other ranks, so ClothDestroy closes it.
@*/
PetscErrorCode ClothRun(Cloth cloth)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(ClothSetUp(cloth));
  PetscCall(InitialStateChanged(cloth));
  if (cloth->run.output[0]) PetscCall(ClothOutputOpen(cloth));
  PetscCall(RunSteps(cloth));
  if (cloth->out) PetscCall(ClothOutputClose(cloth, PETSC_TRUE));
  PetscFunctionReturn(0);
}
