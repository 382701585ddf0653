/* The split of the springs into explicit and implicit, this step's: the criterion's kappa, each
   spring's verdict, the implicit particles and their rows in the system, and the subregions. The
   integrator's type decides the verdicts (its split op: integrators/); this object holds them and
   numbers the rows. */
#ifndef CLOTH_SPLIT_H
#define CLOTH_SPLIT_H

#include "clothimpl.h"

/* -hc_system_pattern: which particles are rows of the matrix and which springs have blocks in it
   (split.c, NumberRows): exactly this step's implicit ones (rebuilt whenever they change), a
   superset kept while it covers them, or every free particle and spring for the whole run */
typedef enum {
  CLOTH_PATTERN_EXACT,
  CLOTH_PATTERN_SUPERSET,
  CLOTH_PATTERN_FULL
} ClothPatternKind;
PETSC_INTERN const char *const ClothPatternKinds[];

struct _ClothSplit {
  PetscReal        threshold;         /* -hc_hybrid_threshold: the kappa bound of the criterion */
  PetscBool        all_rows;          /* -hc_system_all_rows: every free particle is a row */
  PetscBool       *implicit;          /* local springs: this step's verdict */
  PetscBool       *implicit_prev;     /* local springs: the verdict the matrix was built for */
  PetscReal       *kappa;             /* owned: the largest kappa over families (0 where not evaluated) */
  PetscBool       *implicit_particle; /* owned + ghosts: touches an implicit spring (pinned: never) */
  PetscInt        *row;               /* owned + ghosts: global row block of the system, -1 if none */
  PetscInt         nimplicit_local;   /* owned implicit particles */
  PetscInt         nrows_local;       /* owned rows of this step's system: the pattern's (0 if nothing is) */
  PetscBool        pattern_changed;   /* the implicit springs differ from last step's (or the matrix is new) */
  /* the matrix's pattern, which may be a superset of this step's implicit rows and springs: a row
     of the pattern whose particle is not implicit this step is inert (diagonal m, right-hand side
     0, solution 0), a spring of the pattern that is explicit this step has its blocks held at 0 */
  ClothPatternKind pattern;                         /* -hc_system_pattern */
  PetscInt        *prow;                            /* owned + ghosts: row block in the pattern, -1 if none */
  PetscBool       *pspring;                         /* local springs: has its blocks in the pattern */
  PetscInt         npattern_local, npattern_global; /* rows of the pattern (global -1: none built yet) */
  PetscInt         npattern_springs;                /* springs of the pattern, on all ranks */
  PetscBool        rebuild;                         /* a new pattern: the matrix must be made for it (assembly clears it) */
  PetscBool       *crossing;                        /* owned: its subregion has particles on other ranks */
  PetscInt        *subregion;                       /* owned: its subregion's smallest row (-1: not implicit) */
};
typedef struct _ClothSplit *ClothSplit;

/* What the subregion count found */
typedef struct {
  PetscInt count, largest, crossing;
  PetscInt per_rank[2]; /* the fewest and the most with particles on a rank */
} ClothSubregionReport;

PETSC_INTERN PetscErrorCode ClothSplitCreate(ClothSplit *);
PETSC_INTERN PetscErrorCode ClothSplitSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothSplitSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothSplitReset(Cloth);
PETSC_INTERN PetscErrorCode ClothSplitDestroy(Cloth);
PETSC_INTERN PetscErrorCode ClothSplitAll(Cloth, PetscBool);
PETSC_INTERN PetscErrorCode ClothSplitNumberRows(Cloth);
PETSC_INTERN PetscErrorCode ClothFamilyStiffness(Cloth, PetscReal[], PetscReal[]);
PETSC_INTERN PetscErrorCode ClothCountSubregions(Cloth, ClothSubregionReport *);

#endif
