/* The split of the springs into explicit and implicit, this step's: the criterion's kappa, each
   spring's verdict, the implicit particles and their rows in the system, and the subregions. The
   integrator's type decides the verdicts (its split op: integrators/); this object holds them and
   numbers the rows. */
#ifndef CLOTH_SPLIT_H
#define CLOTH_SPLIT_H

#include "clothimpl.h"

struct _ClothSplit {
  PetscReal  threshold;         /* -hc_hybrid_threshold: the kappa bound of the criterion */
  PetscBool  all_rows;          /* -hc_system_all_rows: every free particle is a row */
  PetscBool *implicit;          /* local springs: this step's verdict */
  PetscBool *implicit_prev;     /* local springs: the verdict the matrix was built for */
  PetscReal *kappa;             /* owned: the largest kappa over families (0 where not evaluated) */
  PetscBool *implicit_particle; /* owned + ghosts: touches an implicit spring (pinned: never) */
  PetscInt  *row;               /* owned + ghosts: global row block of the system, -1 if none */
  PetscInt   nimplicit_local;   /* owned implicit particles */
  PetscInt   nrows_local;       /* owned rows: the implicit particles, or every free one with all_rows */
  PetscBool  pattern_changed;   /* the implicit springs differ from those the matrix was built for */
  PetscBool *crossing;          /* owned: its subregion has particles on other ranks */
};
typedef struct _ClothSplit *ClothSplit;

/* What the subregion count found */
typedef struct {
  PetscInt count, largest, crossing;
} ClothSubregionReport;

PETSC_INTERN PetscErrorCode ClothSplitCreate(ClothSplit *);
PETSC_INTERN PetscErrorCode ClothSplitSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothSplitSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothSplitDestroy(ClothSplit *);
PETSC_INTERN PetscErrorCode ClothSplitAll(Cloth, PetscBool);
PETSC_INTERN PetscErrorCode ClothSplitNumberRows(Cloth);
PETSC_INTERN PetscErrorCode ClothFamilyStiffness(Cloth, PetscReal[], PetscReal[]);
PETSC_INTERN PetscErrorCode ClothCountSubregions(Cloth, ClothSubregionReport *);

#endif
