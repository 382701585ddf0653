/* The split object: this step's verdicts, the implicit particles and their rows, and what the
   criterion needs of the springs (split.h). Which springs are implicit is the integrator's type's
   to say (its split op, integrators/); the paper's criterion is integrators/hybrid.c. */
#include "split.h"
#include "model/model.h"
#include "parallel/parallel.h"

const char *const ClothPatternKinds[] = {"exact", "superset", "full", "ClothPatternKind", "CLOTH_PATTERN_", NULL};

/* -hc_system_pattern superset: the pattern is rebuilt smaller once it has more than this many
   times the springs a new one would have (docs/assembly.md) */
#define PATTERN_SHRINK_RATIO 2
/* ... and a new one is the exact pattern while more than this fraction of the implicit springs
   changed since the last step */
#define PATTERN_CHURN_FRACTION 0.1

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
  PetscCall(PetscCalloc3(nt, &split->row, nl, &split->crossing, nl, &split->subregion));
  PetscCall(PetscCalloc2(nt, &split->prow, ns, &split->pspring));
  for (PetscInt l = 0; l < nt; l++) split->row[l] = split->prow[l] = -1;
  split->npattern_local  = 0;
  split->npattern_global = -1;
  PetscFunctionReturn(0);
}

/* What ClothSplitSetUp made for the particles and springs a rank holds; the options stay */
PetscErrorCode ClothSplitReset(Cloth cloth)
{
  ClothSplit split = cloth->split;

  PetscFunctionBegin;
  PetscCall(PetscFree4(split->implicit, split->implicit_prev, split->kappa, split->implicit_particle));
  PetscCall(PetscFree3(split->row, split->crossing, split->subregion));
  PetscCall(PetscFree2(split->prow, split->pspring));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSplitDestroy(Cloth cloth)
{
  PetscFunctionBegin;
  if (!cloth->split) PetscFunctionReturn(0);
  PetscCall(ClothSplitReset(cloth));
  PetscCall(PetscFree(cloth->split));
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

/* The springs a pattern of the given kind would have blocks for: this step's implicit ones
   (exact); every spring at a free particle (full); or (superset) every spring of a family that is
   implicit at one of its free ends, so a family going implicit at a particle, or the implicit
   region growing by one spring, stays inside, and with keep the current pattern's springs too.
   fam[] (owned + ghosts): the families implicit at each particle, a bitmask, as their owners see
   them, so ranks sharing a spring agree. Returns how many on this rank. */
static PetscInt PatternSprings(Cloth cloth, ClothPatternKind kind, const PetscInt fam[], PetscBool keep, PetscBool *in)
{
  ClothSplit split = cloth->split;
  PetscInt   n     = 0;

  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt  a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1], bit = 1 << cloth->springs.family[s];
    const PetscBool fa = !cloth->pinned[a], fb = !cloth->pinned[b];
    PetscBool       on;

    if (kind == CLOTH_PATTERN_EXACT) on = split->implicit[s];
    else if (kind == CLOTH_PATTERN_FULL) on = (PetscBool)(fa || fb);
    else on = (PetscBool)(split->implicit[s] || (fa && (fam[a] & bit)) || (fb && (fam[b] & bit)) || (keep && split->pspring[s]));
    if (in) in[s] = on;
    n += on;
  }
  return n;
}

/* The families implicit at each particle (owned + ghosts), as their owners see them */
static PetscErrorCode ImplicitFamilies(Cloth cloth, PetscInt fam[])
{
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt      *own;
  PetscReal     *o, *all;

  PetscFunctionBegin;
  PetscCall(PetscCalloc1(nt, &own));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!cloth->split->implicit[s]) continue;
    own[cloth->springs.ends[2 * s]] |= 1 << cloth->springs.family[s];
    own[cloth->springs.ends[2 * s + 1]] |= 1 << cloth->springs.family[s];
  }
  PetscCall(PetscMalloc2(nl, &o, nt, &all));
  for (PetscInt l = 0; l < nl; l++) o[l] = own[l];
  PetscCall(ClothExchangeLabels(cloth, o, all));
  for (PetscInt l = 0; l < nt; l++) fam[l] = (PetscInt)all[l];
  PetscCall(PetscFree2(o, all));
  PetscCall(PetscFree(own));
  PetscFunctionReturn(0);
}

/* A new pattern of the given kind: its springs, and its rows (every free end of them, every free
   particle with all_rows), numbered contiguously per rank, on owned particles and ghosts */
static PetscErrorCode PatternBuild(Cloth cloth, ClothPatternKind kind, PetscBool keep)
{
  ClothSplit     split = cloth->split;
  const PetscInt nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt       n = 0, start, *fam, ns;
  PetscReal     *own, *all;
  PetscBool     *rows;

  PetscFunctionBegin;
  PetscCall(PetscMalloc1(nt, &fam));
  if (kind == CLOTH_PATTERN_SUPERSET) PetscCall(ImplicitFamilies(cloth, fam));
  ns = PatternSprings(cloth, kind, fam, keep, split->pspring);
  PetscCall(PetscFree(fam));
  PetscCallMPI(MPIU_Allreduce(&ns, &split->npattern_springs, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  PetscCall(PetscCalloc1(nt, &rows));
  for (PetscInt l = 0; l < nl; l++) rows[l] = (PetscBool)(split->implicit_particle[l] || (split->all_rows && !cloth->pinned[l]));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!split->pspring[s]) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e];

      if (!cloth->pinned[p]) rows[p] = PETSC_TRUE;
    }
  }
  for (PetscInt l = 0; l < nl; l++) n += rows[l];
  PetscCall(PetscMalloc2(nl, &own, nt, &all));
  PetscCallMPI(MPI_Scan(&n, &start, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  start -= n;
  for (PetscInt l = 0, k = start; l < nl; l++) own[l] = rows[l] ? k++ : -1;
  PetscCall(ClothExchangeLabels(cloth, own, all));
  for (PetscInt l = 0; l < nt; l++) split->prow[l] = (PetscInt)all[l];
  PetscCall(PetscFree2(own, all));
  PetscCall(PetscFree(rows));
  split->npattern_local = n;
  PetscCallMPI(MPIU_Allreduce(&n, &split->npattern_global, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  split->rebuild         = PETSC_TRUE;
  split->pattern_changed = PETSC_TRUE;
  PetscFunctionReturn(0);
}

/* After the type's split op set this step's verdicts: the implicit particles, their rows of the
   system, and whether the matrix's pattern still serves (else a new one, and with it a new matrix).
   The exact pattern is rebuilt whenever the implicit springs change; the full one only once; the
   superset one when an implicit spring is not in it (the set grew past it), or when it has more
   than PATTERN_SHRINK_RATIO times the springs a new one would have (the set shrank well below it). */
PetscErrorCode ClothSplitNumberRows(Cloth cloth)
{
  ClothSplit       split = cloth->split;
  const PetscInt   nl = cloth->nlocal, nt = nl + cloth->nghost;
  PetscInt         local[4] = {0, 0, 0, 0}, total[4]; /* implicit particles, implicit springs outside the pattern, springs that changed, implicit springs */
  PetscReal       *rows, *lrows;
  PetscBool        build, keep = PETSC_FALSE;
  ClothPatternKind kind;

  PetscFunctionBegin;
  for (PetscInt l = 0; l < nt; l++) split->implicit_particle[l] = PETSC_FALSE;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    if (!split->implicit[s]) continue;
    for (PetscInt e = 0; e < 2; e++) {
      const PetscInt p = cloth->springs.ends[2 * s + e];

      if (!cloth->pinned[p]) split->implicit_particle[p] = PETSC_TRUE;
    }
  }
  for (PetscInt l = 0; l < nl; l++) local[0] += split->implicit_particle[l];
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    local[1] += split->implicit[s] && !split->pspring[s];
    local[2] += split->implicit[s] != split->implicit_prev[s];
    local[3] += split->implicit[s];
  }
  PetscCallMPI(MPIU_Allreduce(local, total, 4, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  split->nimplicit_local = local[0];
  split->pattern_changed = (PetscBool)(total[2] > 0);
  PetscCall(PetscArraycpy(split->implicit_prev, split->implicit, cloth->springs.n));

  /* the pattern: does the one we have still serve? If not, which kind is the new one? */
  kind = split->all_rows && split->pattern != CLOTH_PATTERN_EXACT ? CLOTH_PATTERN_FULL : split->pattern;
  if (split->pattern == CLOTH_PATTERN_SUPERSET && !split->all_rows) {
    /* a set that churns: no margin would hold it, so the smallest pattern, the exact one */
    if (split->npattern_global >= 0 && total[2] > PATTERN_CHURN_FRACTION * total[3]) kind = CLOTH_PATTERN_EXACT;
  }
  if (split->npattern_global < 0) build = (PetscBool)(total[0] > 0 || split->all_rows);
  else if (split->pattern == CLOTH_PATTERN_EXACT) build = split->pattern_changed;
  else if (split->pattern == CLOTH_PATTERN_FULL || split->all_rows || !total[0]) build = PETSC_FALSE;
  else if (total[1]) build = keep = PETSC_TRUE;          /* grown past it: a superset keeps the old one's springs too */
  else if (!split->pattern_changed) build = PETSC_FALSE; /* the same set as last step, which kept it */
  else {
    /* shrunk well below it? Against the superset pattern a new one would be */
    PetscInt *fam, want, n;

    PetscCall(PetscMalloc1(nt, &fam));
    PetscCall(ImplicitFamilies(cloth, fam));
    n = PatternSprings(cloth, CLOTH_PATTERN_SUPERSET, fam, PETSC_FALSE, NULL);
    PetscCall(PetscFree(fam));
    PetscCallMPI(MPIU_Allreduce(&n, &want, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
    build = (PetscBool)(split->npattern_springs > PATTERN_SHRINK_RATIO * want);
  }
  if (build) PetscCall(PatternBuild(cloth, kind, keep));

  /* this step's rows: the implicit particles' (every free one's with all_rows) rows of the pattern */
  split->nrows_local = total[0] || split->all_rows ? split->npattern_local : 0;
  PetscCall(PetscMalloc2(nl, &rows, nt, &lrows));
  for (PetscInt l = 0; l < nl; l++) rows[l] = (split->all_rows ? !cloth->pinned[l] : split->implicit_particle[l]) ? split->prow[l] : -1;
  PetscCall(ClothExchangeLabels(cloth, rows, lrows));
  for (PetscInt l = 0; l < nt; l++) split->row[l] = (PetscInt)lrows[l];
  PetscCall(PetscFree2(rows, lrows));
  PetscFunctionReturn(0);
}
