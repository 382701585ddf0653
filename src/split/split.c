/* The split object: this step's verdicts, the implicit particles and their rows, and what the
   criterion needs of the springs (split.h). Which springs are implicit is the integrator's type's
   to say (its split op, integrators/); the paper's criterion is integrators/hybrid.c. */
#include "split.h"
#include "model/model.h"
#include "parallel/parallel.h"

const char *const ClothPatternKinds[] = {"exact", "superset", "full", "ClothPatternKind", "CLOTH_PATTERN_", NULL};

/* -hc_system_pattern superset: a new pattern takes all free particles once its rows would be more
   than this fraction of them, and the pattern is rebuilt smaller once it has more than this many
   times the rows a new one would have (docs/assembly.md) */
#define PATTERN_FULL_FRACTION 0.5
#define PATTERN_SHRINK_RATIO  3

PetscErrorCode ClothSplitCreate(ClothSplit *split)
{
  PetscFunctionBegin;
  PetscCall(PetscNew(split));
  (*split)->threshold = 0.2;
  (*split)->pattern   = CLOTH_PATTERN_SUPERSET;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSplitSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);

  PetscFunctionBegin;
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_hybrid_threshold",
                             "Bound on kappa = (h/m)(k_s h + 2 k_d) below which a particle's springs are explicit", CLOTH_NONNEGATIVE, &cloth->split->threshold,
                             NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_system_all_rows",
                             "Put every free particle into the linear system, explicit ones as diagonal rows (to measure what leaving them out saves)",
                             &cloth->split->all_rows, NULL));
  {
    PetscInt kind = cloth->split->pattern;

    PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_system_pattern",
                                "The matrix's pattern: exact (this step's implicit springs, rebuilt when they change), superset (kept while it covers "
                                "them, explicit entries held at zero), full (every free particle and spring, built once)",
                                ClothPatternKinds, 3, &kind, NULL));
    cloth->split->pattern = (ClothPatternKind)kind;
  }
  PetscFunctionReturn(0);
}

/* Every spring explicit, no particle implicit, kappa 0: the state before the first split */
PetscErrorCode ClothSplitSetUp(Cloth cloth)
{
  ClothSplit     split = cloth->split;
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost, ns = cloth->springs.n;

  PetscFunctionBegin;
  PetscCall(PetscCalloc4(ns, &split->implicit, ns, &split->implicit_prev, nl, &split->kappa, nt, &split->implicit_particle));
  PetscCall(PetscCalloc2(nt, &split->row, nl, &split->crossing));
  PetscCall(PetscCalloc2(nt, &split->prow, ns, &split->pspring));
  for (PetscInt l = 0; l < nt; l++) split->row[l] = split->prow[l] = -1;
  split->npattern_local  = 0;
  split->npattern_global = -1;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSplitDestroy(ClothSplit *split)
{
  PetscFunctionBegin;
  if (!*split) PetscFunctionReturn(0);
  PetscCall(PetscFree4((*split)->implicit, (*split)->implicit_prev, (*split)->kappa, (*split)->implicit_particle));
  PetscCall(PetscFree2((*split)->row, (*split)->crossing));
  PetscCall(PetscFree2((*split)->prow, (*split)->pspring));
  PetscCall(PetscFree(*split));
  PetscFunctionReturn(0);
}

/* Every spring implicit (but those between two pins), or every one explicit */
PetscErrorCode ClothSplitAll(Cloth cloth, PetscBool implicit)
{
  PetscFunctionBegin;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    cloth->split->implicit[s] = (PetscBool)(implicit && !(cloth->pinned[a] && cloth->pinned[b]));
  }
  PetscFunctionReturn(0);
}

/* k_F and kd_F of every owned particle and family (the rule above), CLOTH_NUM_FAMILIES each,
   from the current positions (their ghosts must be current) */
PetscErrorCode ClothFamilyStiffness(Cloth cloth, PetscReal kmax[], PetscReal kdmax[])
{
  const PetscInt     nl = cloth->nlocal;
  Vec                Xl;
  const PetscScalar *x;

  PetscFunctionBegin;
  PetscCall(PetscArrayzero(kmax, CLOTH_NUM_FAMILIES * nl));
  PetscCall(PetscArrayzero(kdmax, CLOTH_NUM_FAMILIES * nl));
  PetscCall(VecGhostGetLocalForm(cloth->X, &Xl));
  PetscCall(VecGetArrayRead(Xl, &x));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt             a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];
    const ClothSpringFamily    fam = cloth->springs.family[s];
    const ClothSpringMaterial *mat = ClothSpringMaterialOf(cloth, s);
    const PetscReal            kt  = ClothSpringTangentStiffness(&x[3 * a], &x[3 * b], cloth->springs.rest[s], fam, mat);

    if (a < nl) {
      kmax[CLOTH_NUM_FAMILIES * a + fam]  = PetscMax(kmax[CLOTH_NUM_FAMILIES * a + fam], kt);
      kdmax[CLOTH_NUM_FAMILIES * a + fam] = PetscMax(kdmax[CLOTH_NUM_FAMILIES * a + fam], mat->kd);
    }
    if (b < nl) {
      kmax[CLOTH_NUM_FAMILIES * b + fam]  = PetscMax(kmax[CLOTH_NUM_FAMILIES * b + fam], kt);
      kdmax[CLOTH_NUM_FAMILIES * b + fam] = PetscMax(kdmax[CLOTH_NUM_FAMILIES * b + fam], mat->kd);
    }
  }
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(cloth->X, &Xl));
  PetscFunctionReturn(0);
}

/* The particles a new pattern makes rows of (owned; in[] of owned and ghosts on entry: this step's
   implicit particles as this rank knows them), and how many there are on all ranks */
static PetscErrorCode PatternRows(Cloth cloth, ClothPatternKind kind, const PetscBool in[], PetscBool rows[], PetscInt *total)
{
  ClothSplit     split = cloth->split;
  const PetscInt nl    = cloth->nlocal;
  PetscInt       n     = 0;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < nl; l++) rows[l] = split->all_rows || kind == CLOTH_PATTERN_FULL ? !cloth->pinned[l] : in[l];
  if (kind == CLOTH_PATTERN_SUPERSET && !split->all_rows) {
    /* one spring further: the free particles that share a spring with an implicit one */
    for (PetscInt s = 0; s < cloth->springs.n; s++) {
      const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

      if (a < nl && in[b] && !cloth->pinned[a]) rows[a] = PETSC_TRUE;
      if (b < nl && in[a] && !cloth->pinned[b]) rows[b] = PETSC_TRUE;
    }
  }
  for (PetscInt l = 0; l < nl; l++) n += rows[l];
  PetscCallMPI(MPIU_Allreduce(&n, total, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  if (kind == CLOTH_PATTERN_SUPERSET && !split->all_rows && *total > PATTERN_FULL_FRACTION * (cloth->layout.np_global - cloth->layout.npinned_global)) {
    PetscCall(PatternRows(cloth, CLOTH_PATTERN_FULL, in, rows, total));
  }
  PetscFunctionReturn(0);
}

/* A new pattern over rows[] (owned): its row numbers, contiguous per rank, on owned particles and
   ghosts, and the springs that have blocks in it */
static PetscErrorCode PatternBuild(Cloth cloth, const PetscBool rows[])
{
  ClothSplit     split = cloth->split;
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt       n = 0, start;
  PetscReal     *own, *all;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < nl; l++) n += rows[l];
  PetscCall(PetscMalloc2(nl, &own, nt, &all));
  PetscCallMPI(MPI_Scan(&n, &start, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  start -= n;
  for (PetscInt l = 0, k = start; l < nl; l++) own[l] = rows[l] ? k++ : -1;
  PetscCall(ClothExchangeLabels(cloth, own, all));
  for (PetscInt l = 0; l < nt; l++) split->prow[l] = (PetscInt)all[l];
  PetscCall(PetscFree2(own, all));
  split->npattern_local = n;
  PetscCallMPI(MPIU_Allreduce(&n, &split->npattern_global, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  /* the exact pattern has the implicit springs' blocks, the others every spring's at a row (one to
     a pinned particle has only its free end's diagonal block) */
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    split->pspring[s] = split->pattern == CLOTH_PATTERN_EXACT ? split->implicit[s] : (PetscBool)(split->prow[a] >= 0 || split->prow[b] >= 0);
  }
  split->rebuild         = PETSC_TRUE;
  split->pattern_changed = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* After the type's split op set this step's verdicts: the implicit particles, their rows of the
   system, and whether the matrix's pattern still serves (else a new one, and with it a new matrix).
   The exact pattern is rebuilt whenever the implicit springs change; the full one only once; the
   superset one when an implicit particle is not among its rows (it grew past it), or when it has
   more than PATTERN_SHRINK_RATIO times the rows a new one would have (it shrank well below it). */
PetscErrorCode ClothSplitNumberRows(Cloth cloth)
{
  ClothSplit     split = cloth->split;
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt       local[3] = {0, 0, 0}, total[3]; /* implicit particles, those without a row of the pattern, whether a spring changed */
  PetscReal     *rows, *lrows;
  PetscBool     *prows = NULL, build;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < nt; l++) split->implicit_particle[l] = PETSC_FALSE;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!split->implicit[s]) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e];

      if (!cloth->pinned[p]) split->implicit_particle[p] = PETSC_TRUE;
    }
  }
  for (PetscInt l = 0; l < nl; l++) {
    local[0] += split->implicit_particle[l];
    local[1] += split->implicit_particle[l] && split->prow[l] < 0;
  }
  for (PetscInt s = 0; s < cloth->springs.n && !local[2]; s++) local[2] = split->implicit[s] != split->implicit_prev[s];
  PetscCallMPI(MPIU_Allreduce(local, total, 3, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  split->nimplicit_local = local[0];
  split->pattern_changed = (PetscBool)(total[2] > 0);
  PetscCall(PetscArraycpy(split->implicit_prev, split->implicit, cloth->springs.n));

  /* the pattern: does the one we have still serve? */
  if (split->npattern_global < 0) build = (PetscBool)(total[0] > 0 || split->all_rows);
  else if (split->pattern == CLOTH_PATTERN_EXACT) build = split->pattern_changed;
  else if (split->pattern == CLOTH_PATTERN_FULL || split->all_rows || !total[0]) build = PETSC_FALSE;
  else build = (PetscBool)(total[1] > 0);
  if (build || (split->pattern == CLOTH_PATTERN_SUPERSET && !split->all_rows && total[0] && split->npattern_global > 0)) {
    PetscInt want;

    PetscCall(PetscMalloc1(nl, &prows));
    PetscCall(PatternRows(cloth, split->pattern, split->implicit_particle, prows, &want));
    if (!build) build = (PetscBool)(split->npattern_global > PATTERN_SHRINK_RATIO * want);
  }
  if (build) {
    if (!prows) {
      PetscInt want;

      PetscCall(PetscMalloc1(nl, &prows));
      PetscCall(PatternRows(cloth, split->pattern, split->implicit_particle, prows, &want));
    }
    PetscCall(PatternBuild(cloth, prows));
  }
  PetscCall(PetscFree(prows));

  /* this step's rows: the implicit particles' (every free one's with all_rows) rows of the pattern */
  split->nrows_local = total[0] || split->all_rows ? split->npattern_local : 0;
  PetscCall(PetscMalloc2(nl, &rows, nt, &lrows));
  for (PetscInt l = 0; l < nl; l++) rows[l] = (split->all_rows ? !cloth->pinned[l] : split->implicit_particle[l]) ? split->prow[l] : -1;
  PetscCall(ClothExchangeLabels(cloth, rows, lrows));
  for (PetscInt l = 0; l < nt; l++) split->row[l] = (PetscInt)lrows[l];
  PetscCall(PetscFree2(rows, lrows));
  PetscFunctionReturn(0);
}
