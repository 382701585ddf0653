/* The implicit system of the semi-implicit step (METHOD.md eq. 5) over the implicit rows, and its
   solves: assembly and refill (assembly.c, aijfill.c), the KSPs and their defaults (ksp.c), the
   solve with its fallback (solve.c), and the subregions solved rank by rank (local_solve.c) */
#ifndef CLOTH_SYSTEM_H
#define CLOTH_SYSTEM_H

#include "clothimpl.h"

/* -hc_solver (policy.c) */
typedef enum {
  CLOTH_SOLVER_AUTO,
  CLOTH_SOLVER_KSP,
  CLOTH_SOLVER_STIFF
} ClothSolverKind;
PETSC_INTERN const char *const ClothSolverKinds[];

/* The stagnation test's state (policy.c); the step's own KSP owns it */
typedef struct {
  void     *converged; /* KSPConvergedDefault's context */
  PetscInt  its;       /* -hc_solver_its */
  PetscBool on;        /* this solve may stagnate */
  PetscBool stagnated; /* it did */
  PetscReal rnorm0;    /* its first residual norm */
} ClothWatch;

struct _ClothSystem {
  /* options */
  PetscBool       fail_error;     /* -hc_ksp_fail error */
  PetscBool       fail_retry;     /* -hc_adapt_tol: a failed solve is reported, and the step retried smaller (integrators/adapt.c) */
  PetscBool       explicit_guess; /* -hc_initial_guess explicit: dv0 = h M^-1 f, as in the paper */
  PetscBool       fallback;       /* -hc_ksp_fallback cg: a failed solve goes on by CG */
  PetscBool       fallback_noted; /* the run said so, once */
  PetscBool       aij_fill;       /* -hc_aij_fill: refill AIJ values in place */
  PetscBool       local_solve;    /* -hc_subregion_solve local */
  /* the matrix, its vectors and its solvers */
  Mat             A;
  Vec             b, dv, r;
  KSP             ksp, fallback_ksp;
  /* this rank's rows as 3x3 blocks, filled per spring and handed to the Mat one row at a time */
  PetscInt       *blk_ptr, *blk_col; /* the pattern's block rows (split.h: its rows and springs) */
  /* 4 per local spring, the blocks of (end, end) and (end, other) per end: this step's (-1 but for
     implicit springs), and the pattern's (pslot = slot + 4 ns, one allocation) */
  PetscInt       *slot, *pslot;
  PetscScalar    *blk_val;
  PetscInt        npreallocs; /* matrices made and preallocated in this run (log event ClothPrealloc) */
  PetscInt       *aij_pos;    /* where each block value lives in the AIJ arrays (aijfill.c) */
  PetscBool       aij_mapped; /* aij_pos is valid for the current matrix */
  /* -hc_solver (policy.c): the choice's options, the stiff KSP, and what the policy remembers */
  ClothSolverKind solver;
  PetscInt        solver_its, direct_max; /* -hc_solver_its, -hc_solver_direct_max */
  PetscBool       rigid_body;             /* -hc_solver_rigid_body */
  KSP             ksp_stiff;
  PetscBool       stiff_direct; /* it was made to factor the system */
  ClothWatch     *watch;        /* the step's own KSP's stagnation test (NULL: none) */
  PetscReal       stiffness;    /* S of this step */
  PetscReal       stagnated_at; /* the smallest S at which it stagnated (0: never) */
  /* -hc_subregion_solve local (local_solve.c): the subregions inside a rank in two groups, those
     the step's own kind of KSP solves and the stiff ones, and those across ranks */
  KSP             ksp_local[2], ksp_cross[2]; /* [0] the step's own kind, [1] stiff */
  PetscBool       local_direct[2];            /* the stiff ones were made to factor their system */
  ClothWatch     *watch_local[2];             /* the stagnation tests of ksp_local[0], ksp_cross[0] */
  Mat             A_local[2], A_cross;
  Vec             b_local[2], x_local[2];
  PetscInt       *local_group; /* owned: the group of its row last step (-1: none) */
};
typedef struct _ClothSystem *ClothSystem;

/* What one solve did */
typedef struct {
  PetscInt           iterations; /* of the KSP, and of its fallback */
  PetscInt           fallbacks;  /* 1: it failed and CG took it on */
  KSPConvergedReason reason;
  PetscReal          residual;         /* true relative residual ||b - A dv|| / ||b|| */
  PetscInt           solver;           /* ClothSolverChoice: which KSP solved, and why */
  PetscReal          estimate;         /* the policy's predicted iterations of the step's own KSP (0: none) */
  PetscInt           stiff_subregions; /* -hc_subregion_solve local: the subregions a stiff KSP solved */
} ClothSolveReport;

PETSC_INTERN PetscErrorCode ClothSystemCreate(ClothSystem *);
PETSC_INTERN PetscErrorCode ClothSystemSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothSystemSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothSystemReset(ClothSystem);
PETSC_INTERN PetscErrorCode ClothSystemDestroy(ClothSystem *);
PETSC_INTERN PetscErrorCode ClothSystemConfigureKSP(Cloth, KSP);
PETSC_INTERN PetscErrorCode ClothSystemSetOperators(Cloth, KSP, Mat, PetscBool);
PETSC_INTERN PetscErrorCode ClothSystemAssemble(Cloth, Vec, Vec, const PetscScalar *, Vec, PetscBool);
PETSC_INTERN PetscErrorCode ClothSystemSolve(Cloth, Vec, ClothSolveReport *);
PETSC_INTERN PetscErrorCode ClothSystemSolveAt(Cloth, Vec, Vec, Vec, Vec, PetscBool, Vec, ClothSolveReport *);
PETSC_INTERN PetscErrorCode ClothSystemSolveLocal(Cloth, ClothSolveReport *);
PETSC_INTERN PetscErrorCode ClothAIJCreate(Cloth);
PETSC_INTERN PetscErrorCode ClothAIJFill(Cloth, PetscBool *);

/* -hc_solver: the policy (policy.c) */
PETSC_INTERN PetscErrorCode ClothSolverSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothSolverWatchKSP(Cloth, KSP, ClothWatch **);
PETSC_INTERN PetscErrorCode ClothSolverCreateStiffKSP(Cloth, MPI_Comm, PetscInt, KSP *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothSolverFitStiffKSP(Cloth, KSP, PetscInt, PetscBool *);
PETSC_INTERN PetscReal      ClothSolverRowStiffness(Cloth, PetscInt, PetscInt);
PETSC_INTERN PetscErrorCode ClothSolverPredict(Cloth, PetscReal, PetscReal *);
PETSC_INTERN PetscErrorCode ClothSolverChoose(Cloth, ClothSolveReport *);
PETSC_INTERN PetscErrorCode ClothSolverAfterKSP(Cloth, ClothSolveReport *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothSolverSolveStiff(Cloth, Vec, ClothSolveReport *);
PETSC_INTERN PetscErrorCode ClothSolverView(Cloth, PetscViewer);

/* -pc_type hcmcsor: multicolour block SOR, Gauss-Seidel across ranks (mcsor.c) */
#define PCHCMCSOR "hcmcsor"
PETSC_INTERN PetscErrorCode ClothPCRegisterHCMCSOR(void);
PETSC_INTERN PetscErrorCode ClothSystemComposeRowKeys(Cloth);

#endif
