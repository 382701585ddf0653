/* The private Cloth struct, shared by the library's files only. */
#ifndef CLOTHIMPL_H
#define CLOTHIMPL_H

#include <hycloth.h>
#include <petsc/private/petscimpl.h>

/* The whole cloth in input numbering, as a mesh source builds it. Every rank builds it at set-up;
   rank 0 keeps it for the output file, the others free it once their local part is extracted. */
typedef struct {
  PetscInt           np;   /* particles */
  PetscReal         *X;    /* rest positions, 3 per particle */
  PetscReal         *mass; /* per particle */
  PetscBool         *pinned;
  PetscInt           ns;   /* springs */
  PetscInt          *ends; /* 2 per spring, input indices */
  ClothSpringFamily *family;
  PetscInt           nfaces;    /* display faces (and the wind's surface) */
  PetscInt           face_size; /* 4: quads, 3: triangles */
  PetscInt          *faces;     /* face_size indices each */
  PetscInt          *region;    /* per particle: its material region, 0 for none (material.c) */
  PetscInt          *face_group; /* per face: its group in the mesh file, -1 for none (obj.c) */
  PetscInt           ngroups;
  char             **groups;     /* the groups' names */
} ClothMesh;

/* Material of one spring family: stretch stiffness k, compression stiffness kc (structural only;
   the others compress with k) and damping kd along the spring */
typedef struct {
  PetscReal k, kc, kd;
} ClothSpringMaterial;

/* The springs a rank computes: those with at least one owned end, ends in local numbering
   (owned particles first, then ghosts, as in VecGhostGetLocalForm) */
typedef struct {
  PetscInt           n;
  PetscInt          *ends;
  ClothSpringFamily *family;
  PetscReal         *rest;
  PetscBool         *implicit; /* this step's verdict of the criterion */
  PetscInt          *region;   /* material region, 0: the cloth's own */
} ClothLocalSprings;

/* A grid rectangle with a material of its own (material.c) */
#define CLOTH_MAX_REGIONS 4
typedef struct {
  PetscInt            rect[4];   /* i0, i1, j0, j1 (grid) */
  char                group[64]; /* or a group of the mesh file */
  ClothSpringMaterial material[CLOTH_NUM_FAMILIES];
  PetscReal           mass_scale;
} ClothRegion;

typedef struct _ClothEffect *ClothEffect;

typedef enum {
  CLOTH_PARTITION_DEFAULT, /* metis on more than one rank, else contiguous */
  CLOTH_PARTITION_CONTIGUOUS,
  CLOTH_PARTITION_METIS,
  CLOTH_PARTITION_METIS_RECURSIVE
} ClothPartitioner;
PETSC_INTERN const char *const ClothPartitioners[];

typedef struct _ClothOps {
  int dummy;
} ClothOps;

struct _p_Cloth {
  PETSCHEADER(ClothOps);
  /* options */
  ClothIntegrator     integrator;
  PetscReal           dt;
  PetscInt            steps;
  PetscReal           threshold; /* kappa bound of the criterion */
  PetscInt            nx, ny;
  PetscReal           width, height;
  PetscReal           particle_mass, density;
  PetscBool           horizontal;
  PetscReal           origin[3];
  PetscReal           initial_stretch;
  PetscReal           pin_velocity[3]; /* every pin moves at it: a cloth pulled by its pins */
  ClothSpringMaterial material[CLOTH_NUM_FAMILIES]; /* the cloth's */
  PetscInt            nregions;
  ClothRegion         regions[CLOTH_MAX_REGIONS];
  PetscReal           gravity[3];
  char                output[PETSC_MAX_PATH_LEN]; /* empty: no output */
  PetscInt            output_every;
  char                checkpoint[PETSC_MAX_PATH_LEN]; /* -hc_checkpoint: empty for none */
  PetscInt            checkpoint_every;
  char                restart[PETSC_MAX_PATH_LEN]; /* -hc_restart: empty for a fresh start */
  PetscInt            restart_step;                /* the step it resumed from, -1 for none */
  PetscBool           monitor, view, test_jacobian;
  PetscBool           progress; /* the progress line on rank 0's stdout */
  ClothPartitioner    partitioner;
  PetscBool           ksp_fail_error;
  PetscBool           explicit_guess; /* dv0 = h M^-1 f, as in the paper */
  PetscInt            newton_its;     /* linearisations per step: 1 is the paper's (newton.c) */
  PetscReal           newton_rtol;
  PetscBool           contact_solve;  /* -hc_contact solve: colliders inside the implicit solve (contact.c) */
  PetscReal           contact_depth;  /* -hc_contact_depth: the penetration, over the spacing, that calls for it */
  PetscBool           ksp_fallback;   /* -hc_ksp_fallback cg: a failed solve goes on by CG (system.c) */
  char                pin_names[PETSC_MAX_PATH_LEN];
  PetscInt           *pin_indices, npin_indices;

  /* the mesh, and who owns what */
  ClothMesh mesh;
  PetscBool user_mesh;
  char      mesh_file[PETSC_MAX_PATH_LEN]; /* -hc_mesh: an OBJ file instead of the grid; empty: the grid */
  PetscInt  nlocal, nghost, rstart; /* owned particles, ghosts, first owned global index */
  PetscInt *ghosts;                 /* global indices of ghosts */
  PetscInt *input_of_global;        /* natural (input) index of each owned and ghost particle */
  PetscReal *mass;                  /* owned + ghosts */
  PetscBool *pinned;                /* owned + ghosts */
  PetscInt   np_global, npinned_global, nfaces_global, face_size;
  PetscInt   nlfaces, *lfaces; /* faces with an owned corner, in local indices (face_size each) */
  PetscInt   edge_cut;       /* springs whose ends are on different ranks */
  PetscReal  load_imbalance; /* largest rank's particles over the mean */
  PetscInt   counts[CLOTH_NUM_FAMILIES];
  ClothLocalSprings springs;

  /* state: ghosted block vectors of positions and velocities */
  Vec        X, V;
  Vec        F;        /* forces on owned particles */
  Vec        Xs, Vs;   /* RK4 stage state */
  Vec        Kx, Kv;   /* RK4 accumulators */
  Vec        label;    /* ghosted scalar vector for per-particle exchange */
  Vec        natural;  /* block vector in input order, for output */
  VecScatter to_natural;

  /* the criterion and the implicit system */
  PetscReal *kappa;    /* owned: the largest kappa over families */
  PetscInt  *row;      /* owned + ghosts: global row block of the implicit system, -1 if none */
  PetscInt   nimplicit_local; /* owned particles with an implicit spring */
  PetscInt   nrows_local;     /* owned rows of the system: the implicit particles, or every free one with -hc_system_rows all */
  PetscBool *implicit_particle; /* owned + ghosts: touches an implicit spring (pinned: never) */
  PetscBool  all_rows;
  PetscBool  reverse_forces; /* -hc_ghost_forces reverse */
  PetscReal  blowup_factor, energy_scale; /* blowup.c */
  PetscObjectState initial_state[2];     /* of X and V when the initial energies were computed */
  PetscBool *crossing;        /* owned: its subregion has particles on other ranks */
  PetscBool  local_solve;     /* -hc_subregion_solve local */
  KSP        ksp_local, ksp_cross;
  Mat        A_local, A_cross;
  Vec        b_local, x_local;
  Mat        A;
  Vec        b, dv, r;
  KSP        ksp;
  Vec        newton_fi0, newton_fk, newton_prev; /* newton.c */
  KSP        ksp_fallback_ksp;
  /* this step's contact constraints (contact.c): for owned + ghosts the kind (0 none, 1 sliding,
     2 sticking), the surface's normal and the prescribed part z of dv; for owned the normal speed
     taken away and the friction; the global count */
  PetscReal *contact_kind, *contact_normal, *contact_dv, *contact_removed, *contact_friction, *contact_spacing;
  PetscInt   ncontacts;
  PetscBool  pattern_changed;
  /* this rank's rows as 3x3 blocks, filled per spring and handed to the Mat one row at a time */
  PetscInt    *blk_ptr, *blk_col, *slot; /* slot: 4 per local spring, block of (end, end) and (end, other) per end */
  PetscScalar *blk_val;
  PetscInt    *aij_pos;  /* where each block value lives in the AIJ arrays (aijfill.c) */
  PetscBool    aij_fill;   /* -hc_aij_fill: refill AIJ values in place */
  PetscBool    aij_mapped; /* aij_pos is valid for the current matrix */
  PetscBool *implicit_prev; /* verdict of the step the matrix was built for */

  /* effects built from the scene */
  ClothEffect effects;

  /* run state */
  PetscReal  time;
  PetscInt   step;
  ClothStats stats;
  PetscBool  setupcalled;
  PetscBool  warned_options;
  struct _ClothOutput *out;
};

/* the material of local spring s */
static inline const ClothSpringMaterial *ClothSpringMaterialOf(Cloth cloth, PetscInt s)
{
  const PetscInt r = cloth->springs.region[s];

  return r ? &cloth->regions[r - 1].material[cloth->springs.family[s]] : &cloth->material[cloth->springs.family[s]];
}

PETSC_INTERN PetscLogEvent CLOTH_Forces, CLOTH_Criterion, CLOTH_Subregions, CLOTH_Assembly, CLOTH_Solve, CLOTH_Ghost, CLOTH_Output, CLOTH_Step, CLOTH_Newton;

/* materials per region (material.c) */
PETSC_INTERN PetscErrorCode ClothRegionsSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothMeshApplyRegions(Cloth, ClothMesh *);

/* mesh sources */
PETSC_INTERN PetscErrorCode ClothMeshCreateGrid(Cloth, ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshCreateOBJ(Cloth, const char[], ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshDestroy(ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshApplyPins(Cloth, ClothMesh *);

/* spring force and Jacobian of one spring (springs.c) */
PETSC_INTERN void      ClothSpringEval(const PetscReal[3], const PetscReal[3], const PetscReal[3], const PetscReal[3], PetscReal, ClothSpringFamily, const ClothSpringMaterial *, PetscReal[3], PetscReal[9], PetscReal[9]);
PETSC_INTERN PetscReal ClothSpringEnergy(const PetscReal[3], const PetscReal[3], PetscReal, ClothSpringFamily, const ClothSpringMaterial *);
PETSC_INTERN PetscReal ClothSpringTangentStiffness(const PetscReal[3], const PetscReal[3], PetscReal, ClothSpringFamily, const ClothSpringMaterial *);

/* who owns which particle (partition.c); ghosts and exchanges (distribute.c) */
PETSC_INTERN PetscErrorCode ClothPartition(Cloth, PetscInt[], PetscInt *, PetscInt *);
PETSC_INTERN PetscErrorCode ClothDistribute(Cloth);
PETSC_INTERN PetscErrorCode ClothGhostUpdate(Cloth, Vec);
PETSC_INTERN PetscErrorCode ClothExchangeLabels(Cloth, const PetscReal[], PetscReal[]);

/* forces and energies (forces.c) */
PETSC_INTERN PetscErrorCode ClothComputeForces(Cloth, Vec, Vec, Vec);
PETSC_INTERN PetscErrorCode ClothComputeImplicitForces(Cloth, Vec, Vec, Vec);
PETSC_INTERN PetscErrorCode ClothComputeEnergies(Cloth, PetscReal *, PetscReal *);

/* criterion and subregions (criterion.c) */
PETSC_INTERN PetscErrorCode ClothEvaluateCriterion(Cloth);
PETSC_INTERN PetscErrorCode ClothFamilyStiffness(Cloth, PetscReal[], PetscReal[]);
PETSC_INTERN PetscErrorCode ClothBlowupSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothBlowupCheck(Cloth);
PETSC_INTERN PetscErrorCode ClothCountSubregions(Cloth, PetscInt *, PetscInt *, PetscInt *);

/* the implicit system (system.c) */
PETSC_INTERN PetscErrorCode ClothSystemCreateKSP(Cloth);
PETSC_INTERN PetscErrorCode ClothSystemSolve(Cloth, Vec);
PETSC_INTERN PetscErrorCode ClothSystemSolveAt(Cloth, Vec, Vec, Vec, Vec, PetscBool, Vec);
PETSC_INTERN PetscErrorCode ClothSystemConfigureKSP(Cloth, KSP);
PETSC_INTERN PetscErrorCode ClothAIJMapCreate(Cloth);
PETSC_INTERN PetscErrorCode ClothAIJFill(Cloth, PetscBool *);
PETSC_INTERN PetscErrorCode ClothSubregionSolve(Cloth);
PETSC_INTERN PetscErrorCode ClothSubregionSolveDestroy(Cloth);

/* contact inside the implicit solve (contact.c) */
PETSC_INTERN PetscErrorCode ClothContactSetUp(Cloth);
PETSC_INTERN PetscErrorCode ClothContactDestroy(Cloth);
PETSC_INTERN PetscErrorCode ClothContactReset(Cloth);
PETSC_INTERN PetscErrorCode ClothContactDetect(Cloth, Vec, PetscBool *);
PETSC_INTERN PetscErrorCode ClothContactFilter(Cloth, PetscScalar *, PetscScalar *, PetscInt);
PETSC_INTERN void           ClothContactProject(Cloth, PetscInt, PetscReal[3]);
PETSC_INTERN PetscErrorCode ClothContactEnforce(Cloth, Vec);
PETSC_INTERN PetscErrorCode ClothContactFriction(Cloth, PetscScalar *);

/* integrators (step.c, rk4.c) */
PETSC_INTERN PetscErrorCode ClothStepEuler(Cloth);
PETSC_INTERN PetscErrorCode ClothNewtonIterate(Cloth, Vec);
PETSC_INTERN PetscErrorCode ClothStepRK4(Cloth);

/* effects (effects/) */
PETSC_INTERN PetscErrorCode ClothEffectsCreate(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsAddForces(Cloth, const PetscReal *, const PetscReal *, PetscReal *, PetscBool);
PETSC_INTERN PetscErrorCode ClothEffectsEnergy(Cloth, const PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsHaveJacobian(Cloth, PetscBool *);
PETSC_INTERN PetscErrorCode ClothEffectsAddJacobian(Cloth, const PetscReal *, const PetscReal *, PetscReal *, PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsConstrain(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsHaveColliders(Cloth, PetscBool *);
PETSC_INTERN void           ClothEffectsClearance(Cloth, const PetscReal[3], PetscReal *, PetscReal[3], PetscReal *);
PETSC_INTERN PetscErrorCode ClothEffectsTestJacobian(Cloth);
PETSC_INTERN PetscErrorCode ClothEffectsWriteShapes(Cloth, PetscErrorCode (*)(Cloth, const char *, const void *, void *), void *);
PETSC_INTERN PetscErrorCode ClothEffectsDestroy(Cloth);

/* output (output.c) */
PETSC_INTERN PetscErrorCode ClothOutputOpen(Cloth);
PETSC_INTERN PetscErrorCode ClothOutputStats(Cloth);
PETSC_INTERN PetscErrorCode ClothOutputStep(Cloth);
PETSC_INTERN PetscErrorCode ClothOutputClose(Cloth, PetscBool);

/* checkpoints (checkpoint.c) */
PETSC_INTERN PetscErrorCode ClothCheckpointWrite(Cloth);
PETSC_INTERN PetscErrorCode ClothRestartRead(Cloth);

#endif
