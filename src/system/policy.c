/* -hc_solver: which KSP solves a step's system (issue 14, docs/solver.md).

   auto (the default for implicit and hybrid) is the policy. The step's own KSP (the integrator's:
   the paper's Richardson + SOR for hybrid, CG + Jacobi for implicit, with the user's -ksp_ and
   -pc_ flags) solves where it converges in few iterations; the stiff KSP (options prefix
   hc_stiff_) solves elsewhere. The rule, per step, from the assembled system: with D_i the diagonal
   block of implicit row i and m_i its mass,
     S = max_i (largest diagonal entry of D_i - m_i) / m_i,
   the stiffness the step adds to the mass (for springs, about (h^2 k + h kd)/m times the springs at
   the particle: the criterion's kappa, summed). On a mass-spring grid Jacobi's spectral radius is
   S / (1 + S); then
     Richardson + SOR (Gauss-Seidel, rate about (S / (1 + S))^2): its = ln(rtol) / (2 ln(S / (1 + S)))
     CG + Jacobi (condition number about 1 + 2 S):                its = sqrt(1 + 2 S) ln(2 / rtol) / 2
   and the step's own KSP solves when that is at most -hc_solver_its. It also stops early when its
   measured rate projects more than -hc_solver_its iterations (a stagnating solve switches after a
   few of them, not after -ksp_max_it), and the stiff KSP goes on from its last iterate; the policy
   then remembers that S and sends every later step as stiff to the stiff KSP at once.

   The stiff KSP: a sparse Cholesky solve (CHOLMOD on one rank, MUMPS across ranks) for systems of
   at most -hc_solver_direct_max rows, CG with algebraic multigrid (ML, or GAMG in a PETSc without
   ML) given the rigid-body near-null space of the current positions above that. Both need a
   symmetric matrix: every block of it is (springs, contacts' filter, and the effects' own blocks,
   checked in tests/test_solver_policy.py). Its flags win:
   -hc_stiff_ksp_type, -hc_stiff_pc_type, ...

   ksp solves every step with the step's own KSP (the solve before the policy); stiff with the
   stiff KSP. Where -ksp_type or -pc_type is given and -hc_solver is not, the user's flags win:
   -hc_solver is ksp. */
#include "system.h"
#include "split/split.h"
#include <petsc/private/kspimpl.h> /* ksp->ttol: the target KSPConvergedDefault set */

const char *const ClothSolverKinds[] = {"auto", "ksp", "stiff"};

/* the rows up to which the stiff KSP factors the system: the stiff drape at N = 128 (49152 rows),
   where CG + ML at rtol 1e-6 already ends 0.65% of the cloth's size from the exact trajectory
   after 2/3 s (docs/tolerance.md) and takes about as long a step as MUMPS on 2 ranks (0.71
   against 0.59 steps/s, docs/solver.md); at N = 256 the factorisation is 9 times slower */
#define DIRECT_MAX_DEFAULT 49152
#define SOLVER_ITS_DEFAULT 200
#define STAGNATION_START   5 /* iterations before the measured rate is believed */

PetscErrorCode ClothSolverSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  ClothSystem s = cloth->system;
  PetscInt    kind;
  PetscBool   set, ksp_given, pc_given;

  PetscFunctionBegin;
  PetscCall(PetscOptionsHasName(NULL, ((PetscObject)cloth)->prefix, "-ksp_type", &ksp_given));
  PetscCall(PetscOptionsHasName(NULL, ((PetscObject)cloth)->prefix, "-pc_type", &pc_given));
  kind = (ksp_given || pc_given) ? CLOTH_SOLVER_KSP : CLOTH_SOLVER_AUTO;
  PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_solver",
                              "Which KSP solves a step: auto (the step's own KSP where the rule predicts few iterations, the stiff KSP -hc_stiff_ elsewhere), "
                              "ksp (the step's own KSP, the default when -ksp_type or -pc_type is given), stiff",
                              ClothSolverKinds, 3, &kind, &set));
  s->solver = (ClothSolverKind)kind;
  if (!s->solver_its) s->solver_its = SOLVER_ITS_DEFAULT;
  PetscCall(ClothOptionsInt(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_solver_its",
                            "-hc_solver auto: the most iterations the step's own KSP may take, predicted or measured, before the stiff KSP solves", 1,
                            &s->solver_its, NULL));
  if (!s->direct_max) s->direct_max = DIRECT_MAX_DEFAULT;
  PetscCall(ClothOptionsInt(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_solver_direct_max",
                            "The stiff KSP factors systems of at most this many rows (sparse Cholesky), above it runs CG with algebraic multigrid", 0,
                            &s->direct_max, NULL));
  s->rigid_body = PETSC_TRUE;
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_solver_rigid_body", "Give GAMG and ML the rigid-body near-null space of the current positions",
                             &s->rigid_body, NULL));
  PetscFunctionReturn(0);
}

/* Stops the step's own KSP when its measured rate projects more than -hc_solver_its iterations,
   after the usual test (KSPConvergedDefault: -ksp_rtol and the rest hold as given). The KSP owns
   this context: a KSP kept from Python outlives the cloth. */
static PetscErrorCode ConvergedOrStagnated(KSP ksp, PetscInt it, PetscReal rnorm, KSPConvergedReason *reason, void *ctx)
{
  ClothWatch *w = (ClothWatch *)ctx;
  PetscReal   rate;

  PetscFunctionBegin;
  PetscCall(KSPConvergedDefault(ksp, it, rnorm, reason, w->converged));
  if (it == 0) w->rnorm0 = rnorm;
  if (*reason || it < STAGNATION_START || !w->on) PetscFunctionReturn(0);
  rate = w->rnorm0 > 0 && rnorm > 0 ? PetscPowReal(rnorm / w->rnorm0, 1.0 / it) : 0;
  if (it >= w->its || rate >= 1 || (rate > 0 && it + PetscLogReal(ksp->ttol / rnorm) / PetscLogReal(rate) > w->its)) {
    w->stagnated = PETSC_TRUE;
    *reason      = KSP_DIVERGED_ITS;
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode WatchDestroy(void *ctx)
{
  ClothWatch *w = (ClothWatch *)ctx;

  PetscFunctionBegin;
  PetscCall(KSPConvergedDefaultDestroy(w->converged));
  PetscCall(PetscFree(w));
  PetscFunctionReturn(0);
}

/* A KSP of the step's own kind under the policy (the global one, and the local solve's): it
   watches for stagnation; *watch is NULL where it cannot (fixed sweeps) */
PetscErrorCode ClothSolverWatchKSP(Cloth cloth, KSP ksp, ClothWatch **watch)
{
  ClothSystem s = cloth->system;
  KSPNormType norm;
  ClothWatch *w;

  PetscFunctionBegin;
  *watch = NULL;
  if (s->solver != CLOTH_SOLVER_AUTO) PetscFunctionReturn(0);
  PetscCall(KSPGetNormType(ksp, &norm));
  if (norm == KSP_NORM_NONE) PetscFunctionReturn(0); /* fixed sweeps: no rate to measure */
  PetscCall(PetscNew(&w));
  PetscCall(KSPConvergedDefaultCreate(&w->converged));
  w->its = s->solver_its;
  PetscCall(KSPSetConvergenceTest(ksp, ConvergedOrStagnated, w, WatchDestroy));
  *watch = w;
  PetscFunctionReturn(0);
}

/* CHOLMOD factors supernodally (dense blocks, through BLAS) once its flops per entry of the factor
   pass supernodal_switch (40 by default), else column by column. With the reference BLAS that
   Debian's PETSc links, the column-by-column factorisation of the stiff drape is faster up to
   N = 64 and slower at N = 128 (1 rank, steps/s, supernodal against simplicial: N = 32 35 / 85,
   N = 64 2.5 / 3.9, N = 128 0.41 / 0.26); a switch of 300 falls between N = 64 and 128. CHOLMOD's
   options have no API in PETSc 3.18, only the options database; -hc_stiff_mat_cholmod_factor or
   _supernodal_switch given win (after the cloth's options prefix, as the stiff KSP's own). */
static PetscErrorCode CholmodSimplicialWhileSmall(Cloth cloth)
{
  PetscBool given, factor;
  char      stiff[256], option[256];

  PetscFunctionBegin;
  PetscCall(ClothOptionsPrefixed(cloth, "hc_stiff_", stiff, sizeof(stiff)));
  PetscCall(PetscOptionsHasName(NULL, stiff + 1, "-mat_cholmod_supernodal_switch", &given));
  PetscCall(PetscOptionsHasName(NULL, stiff + 1, "-mat_cholmod_factor", &factor));
  PetscCall(ClothOptionsPrefixed(cloth, "hc_stiff_mat_cholmod_supernodal_switch", option, sizeof(option)));
  if (!given && !factor) PetscCall(PetscOptionsSetValue(NULL, option, "300"));
  PetscFunctionReturn(0);
}

/* The stiff KSP's defaults for a system of `rows` rows on its communicator, then its hc_stiff_
   flags: a factorisation up to -hc_solver_direct_max rows (*direct), CG + AMG above */
static PetscErrorCode ConfigureStiffKSP(Cloth cloth, KSP ksp, PetscInt rows, PetscBool *direct)
{
  ClothSystem s = cloth->system;
  PetscMPIInt size;
  PetscReal   rtol, abstol;
  PC          pc;
  PetscBool   preonly;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)ksp), &size));
  PetscCall(KSPGetPC(ksp, &pc));
  *direct = (PetscBool)(rows <= s->direct_max);
  if (*direct) {
    PetscCall(KSPSetType(ksp, KSPPREONLY));
    PetscCall(PCSetType(pc, PCCHOLESKY));
    PetscCall(PCFactorSetMatSolverType(pc, size == 1 ? MATSOLVERCHOLMOD : MATSOLVERMUMPS));
    if (size == 1) PetscCall(CholmodSimplicialWhileSmall(cloth));
  } else {
    PetscCall(KSPSetType(ksp, KSPCG));
    PetscCall(KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED));
    /* the step's own tolerance: docs/tolerance.md found no looser one that keeps the stiff drape
       within 1% of the exact trajectory at every size (rtol 1e-4: 0.56% at N = 64, 4% at N = 128) */
    PetscCall(KSPGetTolerances(s->ksp, &rtol, &abstol, NULL, NULL));
    PetscCall(KSPSetTolerances(ksp, rtol, abstol, PETSC_DEFAULT, 10000));
#if defined(PETSC_HAVE_ML)
    PetscCall(PCSetType(pc, PCML));
#else
    PetscCall(PCSetType(pc, PCGAMG));
#endif
  }
  PetscCall(KSPSetFromOptions(ksp));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)ksp, &preonly, KSPPREONLY, KSPNONE, ""));
  /* an iterative stiff KSP goes on from where the step's own stopped; a direct one needs no guess */
  PetscCall(KSPSetInitialGuessNonzero(ksp, (PetscBool)!preonly));
  PetscFunctionReturn(0);
}

/* A stiff KSP on comm for systems of `rows` rows (the global one, and those of the local solve);
   *direct: it was made to factor them */
PetscErrorCode ClothSolverCreateStiffKSP(Cloth cloth, MPI_Comm comm, PetscInt rows, KSP *ksp, PetscBool *direct)
{
  PetscFunctionBegin;
  PetscCall(KSPCreate(comm, ksp));
  PetscCall(KSPSetOptionsPrefix(*ksp, ((PetscObject)cloth)->prefix));
  PetscCall(KSPAppendOptionsPrefix(*ksp, "hc_stiff_"));
  PetscCall(ConfigureStiffKSP(cloth, *ksp, rows, direct));
  PetscFunctionReturn(0);
}

/* A stiff KSP whose system grew past -hc_solver_direct_max (or shrank to it) changes kind: a
   hybrid's implicit region grows as the cloth falls. *direct is what it was made for (the user's
   -hc_stiff_ flags stay as they were read). */
PetscErrorCode ClothSolverFitStiffKSP(Cloth cloth, KSP ksp, PetscInt rows, PetscBool *direct)
{
  PetscFunctionBegin;
  if (*direct != (rows <= cloth->system->direct_max)) PetscCall(ConfigureStiffKSP(cloth, ksp, rows, direct));
  PetscFunctionReturn(0);
}

/* S of the rule at owned particle l, an implicit row: from its assembled diagonal block */
PetscReal ClothSolverRowStiffness(Cloth cloth, PetscInt l, PetscInt rstart)
{
  const PetscScalar *d = &cloth->system->blk_val[9 * cloth->system->blk_ptr[cloth->split->prow[l] - rstart]];
  PetscReal          S = 0;

  for (PetscInt c = 0; c < 3; c++) S = PetscMax(S, (PetscRealPart(d[4 * c]) - cloth->mass[l]) / cloth->mass[l]);
  return S;
}

/* S of the rule, over this step's implicit rows */
static PetscErrorCode Stiffness(Cloth cloth, PetscReal *S)
{
  PetscInt  rstart;
  PetscReal local = 0;

  PetscFunctionBegin;
  PetscCall(VecGetOwnershipRange(cloth->system->b, &rstart, NULL));
  rstart /= 3;
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->split->row[l] >= 0 && cloth->split->prow[l] >= 0) local = PetscMax(local, ClothSolverRowStiffness(cloth, l, rstart));
  PetscCallMPI(MPIU_Allreduce(&local, S, 1, MPIU_REAL, MPIU_MAX, PetscObjectComm((PetscObject)cloth)));
  PetscFunctionReturn(0);
}

/* The rule's prediction of the step's own KSP's iterations at stiffness S (0: no prediction for
   this KSP, which then solves unless it stagnates); the local solve's KSPs are configured alike */
PetscErrorCode ClothSolverPredict(Cloth cloth, PetscReal S, PetscReal *its)
{
  ClothSystem s = cloth->system;
  PetscReal   rtol;
  PetscBool   richardson, cg, sor, jacobi;
  PC          pc;

  PetscFunctionBegin;
  *its = 0;
  PetscCall(KSPGetTolerances(s->ksp, &rtol, NULL, NULL, NULL));
  PetscCall(KSPGetPC(s->ksp, &pc));
  PetscCall(PetscObjectTypeCompare((PetscObject)s->ksp, KSPRICHARDSON, &richardson));
  PetscCall(PetscObjectTypeCompare((PetscObject)s->ksp, KSPCG, &cg));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)pc, &sor, PCSOR, PCHCMCSOR, ""));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)pc, &jacobi, PCJACOBI, PCPBJACOBI, ""));
  if (S <= 0) *its = 1;
  else if (richardson && sor) *its = PetscLogReal(rtol) / (2 * PetscLogReal(S / (1 + S)));
  else if (cg && jacobi) *its = PetscSqrtReal(1 + 2 * S) * PetscLogReal(2 / rtol) / 2;
  if (*its > 0) *its = PetscMax(*its, 1);
  PetscFunctionReturn(0);
}

/* This step's choice; the step's own KSP solves first unless the choice is the stiff KSP */
PetscErrorCode ClothSolverChoose(Cloth cloth, ClothSolveReport *report)
{
  ClothSystem s = cloth->system;
  PetscReal   S;

  PetscFunctionBegin;
  report->solver   = CLOTH_CHOICE_KSP;
  report->estimate = 0;
  if (s->watch) s->watch->on = PETSC_FALSE;
  if (s->solver == CLOTH_SOLVER_KSP || s->local_solve) PetscFunctionReturn(0);
  if (s->solver == CLOTH_SOLVER_STIFF) {
    report->solver = CLOTH_CHOICE_ASKED;
    PetscFunctionReturn(0);
  }
  PetscCall(Stiffness(cloth, &S));
  s->stiffness = S;
  PetscCall(ClothSolverPredict(cloth, S, &report->estimate));
  if (report->estimate > s->solver_its) report->solver = CLOTH_CHOICE_PREDICTED;
  else if (s->stagnated_at > 0 && S >= s->stagnated_at) report->solver = CLOTH_CHOICE_REMEMBERED;
  if (s->watch) s->watch->on = (PetscBool)(report->solver == CLOTH_CHOICE_KSP);
  PetscFunctionReturn(0);
}

/* GAMG and ML coarsen better knowing the rigid-body modes of the current positions (on a pattern
   row that is inert this step as well: its modes are exact there) */
static PetscErrorCode SetRigidBodyModes(Cloth cloth, Vec X)
{
  ClothSystem        s = cloth->system;
  PC                 pc;
  PetscBool          amg;
  Vec                coords;
  MatNullSpace       modes;
  const PetscScalar *x;
  PetscScalar       *c;
  PetscInt           rstart;

  PetscFunctionBegin;
  PetscCall(KSPGetPC(s->ksp_stiff, &pc));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)pc, &amg, PCGAMG, PCML, ""));
  if (!amg || !s->rigid_body) PetscFunctionReturn(0);
  PetscCall(VecDuplicate(s->b, &coords));
  PetscCall(VecSetBlockSize(coords, 3));
  PetscCall(VecGetOwnershipRange(coords, &rstart, NULL));
  rstart /= 3;
  PetscCall(VecGetArrayRead(X, &x));
  PetscCall(VecGetArray(coords, &c));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->split->prow[l] >= 0)
      for (PetscInt k = 0; k < 3; k++) c[3 * (cloth->split->prow[l] - rstart) + k] = x[3 * l + k];
  PetscCall(VecRestoreArray(coords, &c));
  PetscCall(VecRestoreArrayRead(X, &x));
  PetscCall(MatNullSpaceCreateRigidBody(coords, &modes));
  PetscCall(MatSetNearNullSpace(s->A, modes));
  PetscCall(MatNullSpaceDestroy(&modes));
  PetscCall(VecDestroy(&coords));
  PetscFunctionReturn(0);
}

/* A user tuning the solver gives -ksp_view and the like, not -hc_stiff_ksp_view: they show the
   stiff KSP's solve as well as the step's own (whose viewers PETSc calls inside KSPSolve);
   -ksp_view_final_residual prints the true residual solve.c computes after every solve */
static PetscErrorCode ViewLikeTheStepsOwn(Cloth cloth)
{
  ClothSystem s = cloth->system;
  PetscBool   reason;

  PetscFunctionBegin;
  PetscCall(PetscObjectViewFromOptions((PetscObject)s->ksp_stiff, (PetscObject)s->ksp, "-ksp_view"));
  PetscCall(PetscOptionsHasName(NULL, ((PetscObject)cloth)->prefix, "-ksp_converged_reason", &reason));
  if (reason) PetscCall(KSPConvergedReasonView(s->ksp_stiff, PETSC_VIEWER_STDOUT_(PetscObjectComm((PetscObject)cloth))));
  PetscFunctionReturn(0);
}

/* The stiff KSP's solve, from the current dv (the step's own KSP's last iterate after a
   stagnation); X: the positions the system is linearised at */
PetscErrorCode ClothSolverSolveStiff(Cloth cloth, Vec X, ClothSolveReport *report)
{
  ClothSystem s = cloth->system;
  PetscInt    its;

  PetscFunctionBegin;
  if (!s->ksp_stiff) {
    PetscCall(ClothSolverCreateStiffKSP(cloth, PetscObjectComm((PetscObject)cloth), 3 * cloth->split->npattern_global, &s->ksp_stiff, &s->stiff_direct));
    PetscCall(KSPSetOperators(s->ksp_stiff, s->A, s->A));
  } else PetscCall(ClothSolverFitStiffKSP(cloth, s->ksp_stiff, 3 * cloth->split->npattern_global, &s->stiff_direct));
  PetscCall(SetRigidBodyModes(cloth, X));
  PetscCall(PetscObjectViewFromOptions((PetscObject)s->ksp_stiff, (PetscObject)s->ksp, "-ksp_view_pre"));
  PetscCall(KSPSolve(s->ksp_stiff, s->b, s->dv));
  PetscCall(KSPGetIterationNumber(s->ksp_stiff, &its));
  PetscCall(KSPGetConvergedReason(s->ksp_stiff, &report->reason));
  PetscCall(ViewLikeTheStepsOwn(cloth));
  report->iterations += its;
  PetscFunctionReturn(0);
}

/* After the step's own KSP: a stagnation sends this step, and later ones as stiff, to the stiff KSP */
PetscErrorCode ClothSolverAfterKSP(Cloth cloth, ClothSolveReport *report, PetscBool *stiff)
{
  ClothSystem s = cloth->system;

  PetscFunctionBegin;
  *stiff = PETSC_FALSE;
  if (!s->watch || !s->watch->on || !s->watch->stagnated) PetscFunctionReturn(0);
  s->watch->stagnated = PETSC_FALSE;
  s->stagnated_at     = s->stagnated_at > 0 ? PetscMin(s->stagnated_at, s->stiffness) : s->stiffness;
  report->solver      = CLOTH_CHOICE_STAGNATED;
  *stiff              = PETSC_TRUE;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSolverView(Cloth cloth, PetscViewer viewer)
{
  ClothSystem s = cloth->system;

  PetscFunctionBegin;
  if (s->solver == CLOTH_SOLVER_KSP) {
    PetscCall(PetscViewerASCIIPrintf(viewer, "solver: ksp, the step's own KSP every step (-hc_solver ksp)\n"));
    PetscFunctionReturn(0);
  }
  if (s->solver == CLOTH_SOLVER_AUTO)
    PetscCall(
      PetscViewerASCIIPrintf(viewer,
                             "solver: auto: the step's own KSP while it is predicted (from S, the largest stiffness-to-mass ratio of a row) or measured "
                             "to converge in at most %" PetscInt_FMT " iterations (-hc_solver_its), the stiff KSP (-hc_stiff_) elsewhere\n",
                             s->solver_its));
  else PetscCall(PetscViewerASCIIPrintf(viewer, "solver: stiff, the stiff KSP (-hc_stiff_) every step\n"));
  PetscCall(PetscViewerASCIIPrintf(viewer, "stiff KSP: %s for at most %" PetscInt_FMT " rows (-hc_solver_direct_max), CG + %s above%s\n",
                                   "sparse Cholesky (CHOLMOD on one rank, MUMPS across ranks)", s->direct_max,
#if defined(PETSC_HAVE_ML)
                                   "ML",
#else
                                   "GAMG",
#endif
                                   s->rigid_body ? " with the rigid-body near-null space" : ""));
  if (s->local_solve)
    PetscCall(PetscViewerASCIIPrintf(viewer,
                                     "-hc_subregion_solve local: the rule chooses per subregion inside a rank (a stiff KSP on the rank, no communication), "
                                     "and once for the subregions that cross ranks (stats stiff_subregions)\n"));
  if (s->ksp_stiff) PetscCall(KSPView(s->ksp_stiff, viewer));
  PetscFunctionReturn(0);
}
