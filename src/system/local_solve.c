/* -hc_subregion_solve local: the paper's independent subregions, mapped to ranks. A subregion whose
   particles all live on one rank is solved there by a sequential KSP, with no communication (its
   rows couple only to rows of the same rank, so they form a block of the rank's diagonal block);
   the subregions that cross ranks are solved together by one parallel KSP over their rows. The
   KSPs of the step's own kind take the integrator's defaults and the same PETSc flags as the
   global one. Explicit rows of -hc_system_all_rows count as local.

   The policy (-hc_solver, policy.c) chooses per subregion: each subregion inside a rank by the
   rule on its own rows (S, the largest stiffness-to-mass ratio of its rows). Those predicted to
   take at most -hc_solver_its iterations are solved together by the step's own kind of KSP, the
   others together by a stiff KSP on the rank (CHOLMOD, or CG + ML above -hc_solver_direct_max
   rows); both groups are block diagonal, so each subregion is still solved on its own. The
   crossing subregions are one choice, by the largest S over their rows, between the step's own
   KSP and a parallel stiff one (MUMPS, or CG + ML). A KSP of the step's own kind that stagnates
   stops early (the policy's watch): its rows go to the stiff KSP from its last iterate, and the
   policy remembers that S, as in the global solve. The submatrices are refilled in place while
   the implicit springs and the groups stay the same. */
#include "system.h"
#include "split/split.h"

enum {
  GROUP_OWN,   /* inside the rank: the step's own kind of KSP */
  GROUP_STIFF, /* inside the rank: the stiff KSP */
  GROUP_CROSS  /* crossing ranks */
};

/* The policy's choice for rows of stiffness S: the stiff KSP, and why (a ClothSolverChoice) */
static PetscErrorCode Choose(Cloth cloth, PetscReal S, PetscInt *choice, PetscReal *estimate)
{
  ClothSystem s = cloth->system;

  PetscFunctionBegin;
  *choice   = CLOTH_CHOICE_KSP;
  *estimate = 0;
  if (s->solver == CLOTH_SOLVER_KSP) PetscFunctionReturn(0);
  if (s->solver == CLOTH_SOLVER_STIFF) {
    *choice = CLOTH_CHOICE_ASKED;
    PetscFunctionReturn(0);
  }
  PetscCall(ClothSolverPredict(cloth, S, estimate));
  if (*estimate > s->solver_its) *choice = CLOTH_CHOICE_PREDICTED;
  else if (s->stagnated_at > 0 && S >= s->stagnated_at) *choice = CLOTH_CHOICE_REMEMBERED;
  PetscFunctionReturn(0);
}

/* The group of each owned row (-1: not a row): the subregions inside the rank by their own S, the
   crossing ones by the largest S over all crossing rows, *Scross, whose choice is *cross; *choice
   and *estimate are the strongest over this rank's subregions and the crossing ones */
static PetscErrorCode Group(Cloth cloth, PetscInt rstart, PetscInt *group, PetscInt *choice, PetscReal *estimate, PetscReal *Scross, PetscInt *cross)
{
  ClothSplit s = cloth->split;
  PetscInt   nb, c;
  PetscReal *Ssub, Sc = 0, e;

  PetscFunctionBegin;
  PetscCall(VecGetLocalSize(cloth->system->b, &nb));
  nb /= 3;
  PetscCall(PetscCalloc1(nb, &Ssub));
  /* a subregion inside the rank has its smallest row here: its S is kept at that row */
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    if (s->row[l] < 0 || s->subregion[l] < 0) continue;
    if (s->crossing[l]) Sc = PetscMax(Sc, ClothSolverRowStiffness(cloth, l, rstart));
    else Ssub[s->subregion[l] - rstart] = PetscMax(Ssub[s->subregion[l] - rstart], ClothSolverRowStiffness(cloth, l, rstart));
  }
  PetscCallMPI(MPIU_Allreduce(&Sc, Scross, 1, MPIU_REAL, MPIU_MAX, PetscObjectComm((PetscObject)cloth)));
  PetscCall(Choose(cloth, *Scross, cross, estimate));
  *choice = *cross;
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    group[l] = -1;
    if (s->row[l] < 0) continue;
    if (s->subregion[l] >= 0 && s->crossing[l]) group[l] = GROUP_CROSS;
    else if (s->subregion[l] < 0) group[l] = GROUP_OWN; /* an explicit row of -hc_system_all_rows */
    else {
      PetscCall(Choose(cloth, Ssub[s->subregion[l] - rstart], &c, &e));
      group[l]  = c == CLOTH_CHOICE_KSP ? GROUP_OWN : GROUP_STIFF;
      *choice   = PetscMax(*choice, c);
      *estimate = PetscMax(*estimate, e);
    }
  }
  PetscCall(PetscFree(Ssub));
  PetscFunctionReturn(0);
}

/* The local and crossing KSPs, made once */
static PetscErrorCode CreateKSPs(Cloth cloth)
{
  ClothSystem s = cloth->system;

  PetscFunctionBegin;
  if (s->ksp_local[0]) PetscFunctionReturn(0);
  PetscCall(KSPCreate(PETSC_COMM_SELF, &s->ksp_local[0]));
  PetscCall(ClothSystemConfigureKSP(cloth, s->ksp_local[0]));
  PetscCall(ClothSolverWatchKSP(cloth, s->ksp_local[0], &s->watch_local[0]));
  PetscCall(KSPCreate(PetscObjectComm((PetscObject)cloth), &s->ksp_cross[0]));
  PetscCall(ClothSystemConfigureKSP(cloth, s->ksp_cross[0]));
  PetscCall(ClothSolverWatchKSP(cloth, s->ksp_cross[0], &s->watch_local[1]));
  PetscFunctionReturn(0);
}

/* The stiff KSP of a group of `rows` rows on comm, made at its first use and fitted to its size */
static PetscErrorCode StiffKSP(Cloth cloth, MPI_Comm comm, PetscInt rows, KSP *ksp, PetscBool *direct)
{
  PetscFunctionBegin;
  if (!*ksp) PetscCall(ClothSolverCreateStiffKSP(cloth, comm, rows, ksp, direct));
  else PetscCall(ClothSolverFitStiffKSP(cloth, *ksp, rows, direct));
  PetscFunctionReturn(0);
}

/* A KSP's matrix: a new one (a new group, or the first solve of a KSP that sat out while its
   group's matrix was remade) resizes it; a refilled one it already has */
static PetscErrorCode UseMatrix(Cloth cloth, KSP ksp, Mat A)
{
  PetscBool set;
  Mat       current = NULL;

  PetscFunctionBegin;
  PetscCall(KSPGetOperatorsSet(ksp, &set, NULL));
  if (set) PetscCall(KSPGetOperators(ksp, &current, NULL));
  if (current != A) PetscCall(ClothSystemSetOperators(cloth, ksp, A, PETSC_TRUE));
  PetscFunctionReturn(0);
}

/* This rank's rows `rows` (numbered in its diagonal block), solved by ksp from dv's values: the
   submatrix is made when the group is new (remake) and refilled otherwise */
static PetscErrorCode SolveRows(Cloth cloth, KSP ksp, PetscInt n, const PetscInt *rows, PetscBool remake, Mat *A, Vec *b, Vec *x, PetscInt *its,
                                KSPConvergedReason *reason)
{
  ClothSystem        s = cloth->system;
  Mat                Ad;
  IS                 is;
  const PetscScalar *ba, *xl;
  PetscScalar       *bl, *xa;

  PetscFunctionBegin;
  if (remake) {
    PetscCall(MatDestroy(A));
    PetscCall(VecDestroy(b));
    PetscCall(VecDestroy(x));
  }
  PetscCall(MatGetDiagonalBlock(s->A, &Ad));
  PetscCall(ISCreateBlock(PETSC_COMM_SELF, 3, n, rows, PETSC_USE_POINTER, &is));
  PetscCall(MatCreateSubMatrix(Ad, is, is, *A ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX, A));
  PetscCall(ISDestroy(&is));
  if (!*b) PetscCall(MatCreateVecs(*A, x, b));
  PetscCall(VecGetArrayRead(s->b, &ba));
  PetscCall(VecGetArray(s->dv, &xa));
  PetscCall(VecGetArray(*b, &bl));
  PetscCall(VecGetArray(*x, (PetscScalar **)&xl));
  for (PetscInt k = 0; k < n; k++)
    for (PetscInt c = 0; c < 3; c++) {
      bl[3 * k + c]                  = ba[3 * rows[k] + c];
      ((PetscScalar *)xl)[3 * k + c] = xa[3 * rows[k] + c];
    }
  PetscCall(VecRestoreArray(*x, (PetscScalar **)&xl));
  PetscCall(VecRestoreArray(*b, &bl));
  PetscCall(UseMatrix(cloth, ksp, *A));
  PetscCall(KSPSolve(ksp, *b, *x));
  PetscCall(KSPGetIterationNumber(ksp, its));
  PetscCall(KSPGetConvergedReason(ksp, reason));
  PetscCall(VecGetArrayRead(*x, &xl));
  for (PetscInt k = 0; k < n; k++)
    for (PetscInt c = 0; c < 3; c++) xa[3 * rows[k] + c] = xl[3 * k + c];
  PetscCall(VecRestoreArrayRead(*x, &xl));
  PetscCall(VecRestoreArray(s->dv, &xa));
  PetscCall(VecRestoreArrayRead(s->b, &ba));
  PetscFunctionReturn(0);
}

/* The crossing rows, solved by the parallel KSP `ksp` */
static PetscErrorCode SolveCrossing(Cloth cloth, KSP ksp, IS is, PetscInt *its, KSPConvergedReason *reason)
{
  ClothSystem s = cloth->system;
  Vec         bc, xc;

  PetscFunctionBegin;
  PetscCall(VecGetSubVector(s->b, is, &bc));
  PetscCall(VecGetSubVector(s->dv, is, &xc));
  PetscCall(UseMatrix(cloth, ksp, s->A_cross));
  PetscCall(KSPSolve(ksp, bc, xc));
  PetscCall(KSPGetIterationNumber(ksp, its));
  PetscCall(KSPGetConvergedReason(ksp, reason));
  PetscCall(VecRestoreSubVector(s->dv, is, &xc));
  PetscCall(VecRestoreSubVector(s->b, is, &bc));
  PetscFunctionReturn(0);
}

/* Whether the watch of a KSP of the step's own kind stopped its solve, clearing it */
static PetscBool Stagnated(ClothWatch *w)
{
  PetscBool stagnated = (PetscBool)(w && w->stagnated);

  if (w) w->stagnated = PETSC_FALSE;
  return stagnated;
}

PetscErrorCode ClothSystemSolveLocal(Cloth cloth, ClothSolveReport *report)
{
  ClothSystem    s    = cloth->system;
  MPI_Comm       comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt nl   = cloth->nlocal;
  PetscInt       rstart, n[3] = {0, 0, 0}, *rows[3], *group, choice = CLOTH_CHOICE_KSP, cross = CLOTH_CHOICE_KSP, its[2] = {0, 0}, itsmax[2],
                   reasons[2] = {PETSC_MAX_INT, PETSC_MAX_INT}, reasonmin[2];
  PetscInt           mine[2], all[2], ncross_total, nstiff = 0;
  PetscReal          estimate, Scross, stagnated[2] = {PETSC_MAX_REAL, PETSC_MAX_REAL}, Sown = 0;
  PetscBool          remake[2], changed = PETSC_FALSE, cross_stiff = PETSC_FALSE;
  KSPConvergedReason reason;

  PetscFunctionBegin;
  PetscCall(VecGetOwnershipRange(s->b, &rstart, NULL));
  rstart /= 3;
  PetscCall(CreateKSPs(cloth));
  for (PetscInt g = 0; g < 2; g++)
    if (s->watch_local[g]) s->watch_local[g]->on = (PetscBool)(s->solver == CLOTH_SOLVER_AUTO);
  if (!s->local_group) {
    PetscCall(PetscMalloc1(nl, &s->local_group));
    for (PetscInt l = 0; l < nl; l++) s->local_group[l] = -2; /* no step yet */
  }
  PetscCall(PetscMalloc4(nl, &group, nl, &rows[0], nl, &rows[1], nl, &rows[2]));
  PetscCall(Group(cloth, rstart, group, &choice, &estimate, &Scross, &cross));
  for (PetscInt l = 0; l < nl; l++) {
    if (group[l] < 0) continue;
    rows[group[l]][n[group[l]]++] = group[l] == GROUP_CROSS ? cloth->split->row[l] : cloth->split->row[l] - rstart;
    if (group[l] == GROUP_OWN && cloth->split->subregion[l] >= 0) Sown = PetscMax(Sown, ClothSolverRowStiffness(cloth, l, rstart));
    changed = (PetscBool)(changed || group[l] != s->local_group[l]);
  }
  /* the same implicit springs give the same subregions: the submatrices are refilled in place
     while each group keeps its rows */
  remake[0] = remake[1] = (PetscBool)(cloth->split->pattern_changed || changed);

  /* the subregions inside this rank: those of the step's own kind first; if they stagnate, their
     rows join the stiff ones from their last iterates */
  if (n[GROUP_OWN]) {
    PetscCall(SolveRows(cloth, s->ksp_local[0], n[GROUP_OWN], rows[GROUP_OWN], remake[0], &s->A_local[0], &s->b_local[0], &s->x_local[0], &its[0], &reason));
    reasons[0] = reason;
    if (Stagnated(s->watch_local[0])) {
      stagnated[0] = Sown;
      for (PetscInt l = 0; l < nl; l++)
        if (group[l] == GROUP_OWN) group[l] = GROUP_STIFF;
      n[GROUP_STIFF] = 0;
      for (PetscInt l = 0; l < nl; l++)
        if (group[l] == GROUP_STIFF) rows[GROUP_STIFF][n[GROUP_STIFF]++] = cloth->split->row[l] - rstart;
      remake[1]  = PETSC_TRUE;
      reasons[0] = PETSC_MAX_INT;
    }
  }
  if (n[GROUP_STIFF]) {
    PetscInt more;

    PetscCall(StiffKSP(cloth, PETSC_COMM_SELF, 3 * n[GROUP_STIFF], &s->ksp_local[1], &s->local_direct[0]));
    PetscCall(SolveRows(cloth, s->ksp_local[1], n[GROUP_STIFF], rows[GROUP_STIFF], remake[1], &s->A_local[1], &s->b_local[1], &s->x_local[1], &more, &reason));
    its[0] += more;
    reasons[0] = PetscMin(reasons[0], reason);
  }
  PetscCall(PetscArraycpy(s->local_group, group, nl));

  /* the subregions that cross ranks, together */
  PetscCallMPI(MPIU_Allreduce(&n[GROUP_CROSS], &ncross_total, 1, MPIU_INT, MPI_SUM, comm));
  if (ncross_total) {
    IS        is;
    PetscBool stiff = (PetscBool)(cross != CLOTH_CHOICE_KSP); /* the choice for the crossing rows' own S */

    PetscCall(ISCreateBlock(comm, 3, n[GROUP_CROSS], rows[GROUP_CROSS], PETSC_USE_POINTER, &is));
    if (cloth->split->pattern_changed) PetscCall(MatDestroy(&s->A_cross));
    PetscCall(MatCreateSubMatrix(s->A, is, is, s->A_cross ? MAT_REUSE_MATRIX : MAT_INITIAL_MATRIX, &s->A_cross));
    if (!stiff) {
      PetscCall(SolveCrossing(cloth, s->ksp_cross[0], is, &its[1], &reason));
      reasons[1] = reason;
      if (Stagnated(s->watch_local[1])) {
        stagnated[1] = Scross;
        stiff        = PETSC_TRUE;
        reasons[1]   = PETSC_MAX_INT;
      }
    }
    if (stiff) {
      PetscInt more;

      PetscCall(StiffKSP(cloth, comm, 3 * ncross_total, &s->ksp_cross[1], &s->local_direct[1]));
      PetscCall(SolveCrossing(cloth, s->ksp_cross[1], is, &more, &reason));
      its[1] += more;
      reasons[1] = PetscMin(reasons[1], reason);
    }
    PetscCall(ISDestroy(&is));
    cross_stiff = stiff;
  }
  /* the subregions a stiff KSP solved, counted at their smallest row */
  for (PetscInt l = 0; l < nl; l++)
    if (group[l] >= 0 && cloth->split->subregion[l] == cloth->split->row[l]) nstiff += group[l] == GROUP_STIFF || (group[l] == GROUP_CROSS && cross_stiff);
  PetscCallMPI(MPIU_Allreduce(&nstiff, &report->stiff_subregions, 1, MPIU_INT, MPI_SUM, comm));
  PetscCall(PetscFree4(group, rows[0], rows[1], rows[2]));

  /* what the policy remembers, the same on every rank: the smallest S that stagnated anywhere */
  {
    PetscReal least[2];

    PetscCallMPI(MPIU_Allreduce(stagnated, least, 2, MPIU_REAL, MPIU_MIN, comm));
    for (PetscInt g = 0; g < 2; g++)
      if (least[g] < PETSC_MAX_REAL) {
        s->stagnated_at = s->stagnated_at > 0 ? PetscMin(s->stagnated_at, least[g]) : least[g];
        choice          = PetscMax(choice, CLOTH_CHOICE_STAGNATED);
      }
  }
  /* report the larger iteration count, a failure of either, and the strongest choice */
  mine[0] = choice;
  mine[1] = (PetscInt)PetscCeilReal(estimate);
  PetscCallMPI(MPIU_Allreduce(mine, all, 2, MPIU_INT, MPI_MAX, comm));
  PetscCallMPI(MPIU_Allreduce(its, itsmax, 2, MPIU_INT, MPI_MAX, comm));
  PetscCallMPI(MPIU_Allreduce(reasons, reasonmin, 2, MPIU_INT, MPI_MIN, comm));
  report->solver     = all[0];
  report->estimate   = all[1];
  report->iterations = PetscMax(itsmax[0], itsmax[1]);
  reason             = (KSPConvergedReason)PetscMin(reasonmin[0], reasonmin[1]);
  report->reason     = reason == PETSC_MAX_INT ? KSP_CONVERGED_ITS : reason;
  PetscFunctionReturn(0);
}
