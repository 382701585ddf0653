/* hycloth: a distributed mass-spring cloth solver with the locally adaptive hybrid
   (explicit/implicit) integration of the paper in shared/paper, on PETSc.

   Life cycle, in the manner of every PETSc object:
     ClothCreate -> ClothSetFromOptions -> ClothSetUp -> ClothRun (or ClothStep ...) -> ClothDestroy */
#ifndef HYCLOTH_H
#define HYCLOTH_H

#include <petscksp.h>

typedef struct _p_Cloth *Cloth;

PETSC_EXTERN PetscClassId CLOTH_CLASSID;

/* The integrator: a type, chosen by ClothSetType or -hc_integrator; ClothRegister adds one */
typedef const char *ClothType;
#define CLOTHEXPLICIT   "explicit"    /* symplectic Euler */
#define CLOTHRK4        "rk4"         /* classical Runge-Kutta 4, the paper's explicit baseline */
#define CLOTHIMPLICIT   "implicit"    /* Baraff-Witkin semi-implicit backward Euler, every spring in the system */
#define CLOTHHYBRID     "hybrid"      /* the paper's method: springs implicit only where the criterion fails */
#define CLOTHBDF2       "bdf2"        /* second-order backward differences (Choi and Ko 2002), every spring in the system */
#define CLOTHHYBRIDBDF2 "hybrid_bdf2" /* bdf2 with the paper's criterion choosing the implicit springs */

typedef enum {
  CLOTH_STRUCTURAL,
  CLOTH_SHEAR,
  CLOTH_BENDING
} ClothSpringFamily;
#define CLOTH_NUM_FAMILIES 3
PETSC_EXTERN const char *const ClothSpringFamilies[];

/* Which KSP solved a step's system, and why (-hc_solver; the stats column solver) */
typedef enum {
  CLOTH_CHOICE_KSP,        /* the step's own KSP: the integrator's solver with the -ksp_/-pc_ flags */
  CLOTH_CHOICE_PREDICTED,  /* the stiff KSP (-hc_stiff_): the step's own was predicted to take more than -hc_solver_its */
  CLOTH_CHOICE_STAGNATED,  /* the stiff KSP, from where the step's own stagnated */
  CLOTH_CHOICE_REMEMBERED, /* the stiff KSP: the step is as stiff as one where the step's own stagnated */
  CLOTH_CHOICE_ASKED       /* the stiff KSP: -hc_solver stiff */
} ClothSolverChoice;

/* What a step reports: the /stats row of the output file */
typedef struct {
  PetscInt           step;
  PetscReal          time;
  PetscReal          kinetic_energy;
  PetscReal          potential_energy; /* elastic + external (gravity) */
  PetscInt           implicit_particles;
  PetscInt           subregions;          /* connected components of the implicit spring graph */
  PetscInt           largest_subregion;   /* particles in the largest one */
  PetscInt           crossing_subregions; /* those with particles on more than one rank */
  PetscInt           ksp_iterations;
  PetscReal          ksp_residual; /* true relative residual ||b - A dv|| / ||b|| after the solve */
  KSPConvergedReason ksp_reason;
  PetscInt           newton_iterations;    /* linearisations of the step: 1, the paper's, or more with -hc_newton_its */
  PetscReal          newton_residual;      /* |R| / (|h f| + |M v|) of the backward Euler residual after them (0: not measured) */
  PetscInt           contacts;             /* particles held on a collider inside the solve (-hc_contact solve) */
  PetscInt           ksp_fallbacks;        /* solves of the step that failed and were taken on by CG (-hc_ksp_fallback) */
  PetscInt           solver;               /* ClothSolverChoice of its (last) solve: which KSP solved, and why (-hc_solver) */
  PetscReal          solver_estimate;      /* -hc_solver auto: the iterations predicted for the step's own KSP (0: none) */
  PetscInt           stiff_subregions;     /* the subregions a stiff KSP solved (-hc_solver; per subregion with -hc_subregion_solve local) */
  PetscReal          external_work;        /* the work done on the cloth so far from outside its energy: wind, drag, moving pins */
  PetscInt           implicit_rows_min;    /* the fewest implicit particles a rank owns this step */
  PetscInt           implicit_rows_max;    /* the most */
  PetscInt           subregions_rank_min;  /* the fewest subregions with particles on a rank (a crossing one counts on each) */
  PetscInt           subregions_rank_max;  /* the most */
  PetscReal          rebalance_seconds;    /* -hc_rebalance: the repartition after this step took this long (0: none) */
  PetscInt           substeps;             /* -hc_adapt_tol: the accepted substeps of this step (1 without it) */
  PetscInt           rejected_substeps;    /* -hc_adapt_tol: those rejected and retried smaller */
  PetscInt           integrator_fallbacks; /* substeps the integrator took again by a safer method: bdf2's that gained energy, as backward Euler */
  PetscInt           self_contacts;        /* -hc_effects self: pairs of the cloth closer than -hc_self_thickness that were pushed apart */
  PetscInt           self_impacts;         /* -hc_effects self: pairs whose motion the continuous check found colliding and stopped */
  PetscInt           self_frozen;          /* -hc_effects self: particles the fail-safe kept where the step started */
  PetscReal          dt_min, dt_max;       /* the accepted substeps' smallest and largest size (s) */
  PetscReal          error_estimate;       /* -hc_adapt_tol: the largest estimated local error of its substeps, over the cloth's size (0: none) */
  PetscReal          wall_seconds;         /* wall time of this step */
} ClothStats;

/* after MPI_Init, before PetscInitialize: every -options_file_yaml file opens and is valid YAML (0), or rank 0 says why (1) */
PETSC_EXTERN int            ClothCheckSceneFiles(MPI_Comm, int, char **);
/* after ClothSetUp: the scene files' hc_ keys are known options the cloth used */
PETSC_EXTERN PetscErrorCode ClothCheckSceneKeys(Cloth, int, char **);

PETSC_EXTERN PetscErrorCode ClothInitializePackage(void);
PETSC_EXTERN PetscErrorCode ClothFinalizePackage(void);

PETSC_EXTERN PetscErrorCode ClothCreate(MPI_Comm, Cloth *);
PETSC_EXTERN PetscErrorCode ClothSetFromOptions(Cloth);
PETSC_EXTERN PetscErrorCode ClothSetUp(Cloth);
PETSC_EXTERN PetscErrorCode ClothStep(Cloth);
PETSC_EXTERN PetscErrorCode ClothRun(Cloth);
PETSC_EXTERN PetscErrorCode ClothView(Cloth, PetscViewer);
PETSC_EXTERN PetscErrorCode ClothDestroy(Cloth *);

/* A mesh given by the caller instead of the grid of -hc_nx x -hc_ny: positions (3 per particle),
   masses, and springs as pairs of particle indices with their family. Rest lengths come from the
   positions; stiffness and damping from the options of each family. Call before ClothSetUp. */
PETSC_EXTERN PetscErrorCode ClothSetParticles(Cloth, PetscInt, const PetscReal[], const PetscReal[]);
PETSC_EXTERN PetscErrorCode ClothSetSprings(Cloth, PetscInt, const PetscInt[], const ClothSpringFamily[]);
PETSC_EXTERN PetscErrorCode ClothSetPinned(Cloth, PetscInt, const PetscInt[]);

/* A mesh of triangles and quads given by the caller, made into the cloth as a -hc_mesh file is
   (docs/meshes.md): nv vertices (3 coordinates each) and nf faces (4 corners each, 0-based, the
   fourth -1 for a triangle), the same arrays on every rank. Springs, masses (-hc_density or
   -hc_mass), display faces and the checks come from the faces; pins from -hc_pin_indices or
   ClothSetPinned. Call before ClothSetFromOptions and ClothSetUp; errors name the face or vertex. */
PETSC_EXTERN PetscErrorCode ClothSetFaces(Cloth, PetscInt, const PetscReal[], PetscInt, const PetscInt[]);

PETSC_EXTERN PetscErrorCode ClothRegister(const char[], PetscErrorCode (*)(Cloth));
PETSC_EXTERN PetscErrorCode ClothSetType(Cloth, ClothType);
PETSC_EXTERN PetscErrorCode ClothGetType(Cloth, ClothType *);
PETSC_EXTERN PetscErrorCode ClothSetTimeStep(Cloth, PetscReal);
PETSC_EXTERN PetscErrorCode ClothSetSteps(Cloth, PetscInt);
PETSC_EXTERN PetscErrorCode ClothGetSteps(Cloth, PetscInt *);
PETSC_EXTERN PetscErrorCode ClothGetTime(Cloth, PetscReal *, PetscInt *);
PETSC_EXTERN PetscErrorCode ClothGetStats(Cloth, ClothStats *);
PETSC_EXTERN PetscErrorCode ClothGetCounts(Cloth, PetscInt *, PetscInt[CLOTH_NUM_FAMILIES]);
PETSC_EXTERN PetscErrorCode ClothGetKSP(Cloth, KSP *);
PETSC_EXTERN PetscErrorCode ClothGetMatrix(Cloth, Mat *);

/* Owned positions and velocities (block size 3, partition order) */
PETSC_EXTERN PetscErrorCode ClothGetPositions(Cloth, Vec *);
PETSC_EXTERN PetscErrorCode ClothRestorePositions(Cloth, Vec *);
PETSC_EXTERN PetscErrorCode ClothGetVelocities(Cloth, Vec *);
PETSC_EXTERN PetscErrorCode ClothRestoreVelocities(Cloth, Vec *);
/* The same in input particle order, in a new Vec the caller destroys */
PETSC_EXTERN PetscErrorCode ClothGetNaturalPositions(Cloth, Vec *);
PETSC_EXTERN PetscErrorCode ClothGetNaturalVelocities(Cloth, Vec *);

/* ---- options prefix, the caller's forces (issue 17) ---- */

/* The options prefix, as PETSc objects have one: before ClothSetFromOptions, so that two cloths in
   one process read different options. Every option the cloth reads takes it: -PREFIXhc_nx, the
   KSP's -PREFIXksp_type, the stiff KSP's -PREFIXhc_stiff_, the fallback's -PREFIXhc_fallback_,
   the matrix's -PREFIXmat_type, the partitioner's -PREFIXhc_mat_partitioning_ (docs/options.md) */
PETSC_EXTERN PetscErrorCode ClothSetOptionsPrefix(Cloth, const char[]);
PETSC_EXTERN PetscErrorCode ClothAppendOptionsPrefix(Cloth, const char[]);
PETSC_EXTERN PetscErrorCode ClothGetOptionsPrefix(Cloth, const char *[]);

/* A force of the caller's, added to F (owned particles, block size 3, partition order) at time t,
   positions X and velocities V (copies); see ClothAddForce in src/cloth/accessors.c */
typedef PetscErrorCode (*ClothForceFunction)(Cloth, PetscReal, Vec, Vec, Vec, void *);
PETSC_EXTERN PetscErrorCode ClothAddForce(Cloth, ClothForceFunction, void *, PetscErrorCode (*)(void **));
PETSC_EXTERN PetscErrorCode ClothGetTimeStep(Cloth, PetscReal *);
/* Masses of the owned particles in partition order, one per particle, in a new Vec the caller destroys */
PETSC_EXTERN PetscErrorCode ClothGetMasses(Cloth, Vec *);

#endif
