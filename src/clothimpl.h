/* The private Cloth: its options, the distributed mesh, the state vectors, the integrator's type
   (ops and method data) and pointers to the phases' sub-objects, each defined in its own folder
   (docs/method.md, "Where things live"). Every folder's files include this header; it includes no
   folder's header, so the folders depend on it and never the other way round. */
#ifndef CLOTHIMPL_H
#define CLOTHIMPL_H

#include <hycloth.h>
#include <petsc/private/petscimpl.h>

/* ---- the model's data ---- */

/* The cloth in input numbering as a mesh source builds it, and as the output file's /mesh shows
   it: this rank's block of it, particles p0 .. p0 + np - 1 of np_global, springs s0 .. s0 + ns - 1
   of ns_global and faces f0 .. f0 + nfaces - 1 of nfaces_global (PetscSplitOwnership's blocks in
   rank order, model/block.c). The grid and a mesh file build their blocks directly; the caller's
   arrays are whole on every rank (p0 = 0, np = np_global) until ClothMeshKeepBlock cuts them, before
   the partition. Spring ends and face corners are input indices. */
typedef struct {
  PetscInt           np, p0, np_global; /* particles */
  PetscReal         *X;                 /* rest positions, 3 per particle */
  PetscReal         *mass;              /* per particle */
  PetscBool         *pinned;
  PetscInt           ns, s0, ns_global; /* springs */
  PetscInt          *ends;              /* 2 per spring, input indices */
  ClothSpringFamily *family;
  PetscInt           nfaces, f0, nfaces_global; /* display faces (and the wind's surface) */
  PetscInt           face_size;                 /* 4: quads, 3: triangles */
  PetscInt          *faces;                     /* face_size indices each */
  PetscInt          *region;                    /* per particle: its material region, 0 for none (model/material.c) */
  PetscInt          *face_group;                /* per face: its group in the mesh file, -1 for none (model/obj.c) */
  PetscInt           ngroups;
  char             **groups; /* the groups' names */
} ClothMesh;

/* The rank whose block of N items (model/block.c) holds item p */
static inline PetscMPIInt ClothBlockOwner(PetscInt N, PetscMPIInt size, PetscInt p)
{
  const PetscInt q = N / size, r = N % size;

  return (PetscMPIInt)(p < r * (q + 1) ? p / (q + 1) : r + (p - r * (q + 1)) / q);
}

/* Material of one spring family: stretch stiffness k, compression stiffness kc (structural only;
   the others compress with k) and damping kd along the spring */
typedef struct {
  PetscReal k, kc, kd;
} ClothSpringMaterial;

/* A grid rectangle or a mesh group with a material of its own (model/material.c) */
#define CLOTH_MAX_REGIONS 4
typedef struct {
  PetscInt            rect[4];   /* i0, i1, j0, j1 (grid) */
  char                group[64]; /* or a group of the mesh file */
  ClothSpringMaterial material[CLOTH_NUM_FAMILIES];
  PetscReal           mass_scale;
} ClothRegion;

/* The materials: the cloth's own per family, and its regions' */
typedef struct {
  ClothSpringMaterial family[CLOTH_NUM_FAMILIES];
  PetscInt            nregions;
  ClothRegion         regions[CLOTH_MAX_REGIONS];
  PetscBool           compression_ahead; /* -hc_compression_ahead: a stretched spring the step compresses gets kc's Jacobian (model/springs.c) */
} ClothMaterials;

/* The grid's shape and the initial state, or the mesh file instead of the grid */
typedef struct {
  PetscInt  nx, ny;
  PetscReal width, height;
  PetscReal particle_mass, density;
  PetscBool horizontal;
  PetscReal origin[3];
  PetscReal initial_stretch;
  char      mesh_file[PETSC_MAX_PATH_LEN]; /* -hc_mesh: an OBJ file instead of the grid; empty: the grid */
  PetscReal merge_tolerance;               /* -hc_mesh_merge_tolerance */
  PetscBool user_mesh;                     /* the caller gave the particles (ClothSetParticles) */
} ClothShapeOptions;

/* How the pins move (integrators/pin_motion.c): on straight lines at -hc_pin_velocity, or twisted:
   each end's pins turn about the axis joining the ends, in opposite directions */
typedef enum {
  CLOTH_PIN_LINEAR,
  CLOTH_PIN_TWIST
} ClothPinMotion;

/* The twist's axis, found from the initial pins at set-up, and the pins' points at the step's end */
typedef struct {
  PetscBool  known;
  PetscReal  point[3], axis[3]; /* at t = 0; the point moves at -hc_pin_velocity */
  PetscReal  radius;            /* the largest pin's distance from the axis */
  PetscReal *target;            /* 6 per owned particle: where a pin is at the step's end, and its velocity (the chord) */
  PetscInt   ntarget;
} ClothPinTwist;

/* Pins, by name or input index, and their motion */
typedef struct {
  char           names[PETSC_MAX_PATH_LEN];
  PetscBool      names_given; /* -hc_pins was given: a mesh of the caller's keeps them (and is told they need the grid) */
  PetscInt      *indices, n;
  PetscReal      velocity[3]; /* every pin moves at it: a cloth pulled by its pins */
  ClothPinMotion motion;      /* -hc_pin_motion */
  PetscReal      twist_rate;  /* -hc_pin_twist_rate (rad/s): each end's angular speed */
  ClothPinTwist  twist;
} ClothPinOptions;

/* What a run writes and prints */
typedef struct {
  char      output[PETSC_MAX_PATH_LEN]; /* empty: no output */
  PetscInt  output_every;
  char      checkpoint[PETSC_MAX_PATH_LEN]; /* -hc_checkpoint: empty for none */
  PetscInt  checkpoint_every;
  PetscBool checkpoint_open;             /* a checkpoint's write failed with its file open: closing it would hang HDF5's collective flush */
  char      restart[PETSC_MAX_PATH_LEN]; /* -hc_restart: empty for a fresh start */
  PetscInt  restart_step;                /* the step it resumed from, -1 for none */
  char     *settings;                    /* the value of every option read, "key value" lines (options.c), kept in checkpoints */
  char      resumed[1024];               /* what a restart changed that may change (io/resume.c), recorded in the output */
  PetscBool monitor, view, test_jacobian;
  PetscBool progress; /* the progress line on rank 0's stdout */
} ClothRunOptions;

/* ---- the distributed mesh ---- */

/* The springs a rank computes: those with at least one owned end, ends in local numbering
   (owned particles first, then ghosts, as in VecGhostGetLocalForm) */
typedef struct {
  PetscInt           n;
  PetscInt          *ends;
  ClothSpringFamily *family;
  PetscReal         *rest;
  PetscInt          *region; /* material region, 0: the cloth's own */
} ClothLocalSprings;

typedef enum {
  CLOTH_PARTITION_DEFAULT, /* metis on more than one rank, else contiguous */
  CLOTH_PARTITION_CONTIGUOUS,
  CLOTH_PARTITION_METIS,
  CLOTH_PARTITION_METIS_RECURSIVE,
  CLOTH_PARTITION_PTSCOTCH,
  CLOTH_PARTITION_GRID
} ClothPartitioner;
PETSC_INTERN const char *const ClothPartitioners[];

/* Who owns what (parallel/): the partition, the ghosts, the map back to input order */
typedef struct {
  ClothPartitioner partitioner;
  PetscBool        reverse_forces;  /* -hc_ghost_forces reverse */
  PetscInt         rstart;          /* first owned global index */
  PetscInt        *ghosts;          /* global indices of ghosts */
  PetscInt        *input_of_global; /* natural (input) index of each owned and ghost particle */
  PetscInt         np_global, npinned_global, nfaces_global, face_size;
  PetscInt         nlfaces, *lfaces;      /* faces with an owned corner, in local indices (face_size each) */
  PetscInt         edge_cut;              /* springs whose ends are on different ranks */
  PetscReal        load_imbalance;        /* largest rank's particles over the mean */
  PetscBool        weigh;                 /* -hc_partition_weights implicit: partition again by the initial split's work (cloth/balance.c) */
  PetscBool        weighted;              /* it did */
  PetscReal        implicit_imbalance[2]; /* the largest rank's implicit particles over the mean, at set-up before and after (0: none) */
  PetscInt         rebalance_every;       /* -hc_rebalance K: check every K steps (0: never) */
  PetscReal        rebalance_threshold;   /* -hc_rebalance_threshold */
  PetscInt         rebalances;            /* done in this run */
  PetscInt         counts[CLOTH_NUM_FAMILIES];
  Vec              label;   /* ghosted scalar vector for per-particle exchange */
  Vec              natural; /* block vector in input order, for output */
  VecScatter       to_natural;
} ClothLayout;

/* How a contact holds a particle inside the solve (contact/) */
typedef enum {
  CLOTH_CONTACT_FREE,
  CLOTH_CONTACT_SLIDING,
  CLOTH_CONTACT_STICKING
} ClothContactKind;

/* ---- the integrator's type (integrators/) ---- */

/* What one step did: the integrator's step fills it, ClothStep writes it into the run's stats */
typedef struct {
  PetscInt           implicit_particles, subregions, largest_subregion, crossing_subregions, subregions_rank_min, subregions_rank_max;
  PetscInt           ksp_iterations, newton_iterations, contacts, ksp_fallbacks, solver, stiff_subregions;
  PetscReal          ksp_residual, newton_residual, solver_estimate;
  PetscInt           substeps, rejected_substeps;              /* -hc_adapt_tol: accepted and rejected */
  PetscInt           integrator_fallbacks;                     /* steps the integrator took again by a safer method (bdf2: backward Euler) */
  PetscInt           self_contacts, self_impacts, self_frozen; /* self-collision: pairs repelled, stopped, particles the fail-safe kept */
  PetscReal          dt_min, dt_max, error_estimate;           /* of the accepted substeps: their sizes, the largest estimated error */
  PetscReal          energies[2];                              /* kinetic and potential of the end state */
  KSPConvergedReason ksp_reason;
} ClothStepReport;

/* The velocities before a step's start that -hc_adapt_tol's controller keeps for the error
   estimates (integrators/adapt.c): v[0] = v_{n-1}, v[1] = v_{n-2}, h[k] the steps that left them */
typedef struct {
  PetscInt  n; /* how many are known: 0, 1 or 2 */
  Vec       v[2];
  PetscReal h[2];
} ClothPast;

/* What differs between integrators (ts->ops in PETSc's TS is the model) */
typedef struct _ClothOps {
  PetscErrorCode (*setfromoptions)(PetscOptionItems *, Cloth); /* type-specific defaults and options */
  PetscErrorCode (*setup)(Cloth);                              /* the method data's vectors */
  PetscErrorCode (*split)(Cloth);                              /* which springs are implicit this step (NULL: none, no system) */
  PetscErrorCode (*configureksp)(Cloth, KSP);                  /* the type's default solver (NULL: it solves nothing) */
  PetscErrorCode (*step)(Cloth, ClothStepReport *);
  PetscErrorCode (*estimate)(Cloth, Vec, const ClothPast *, Vec, Vec, PetscInt *); /* the last step's local error from its start velocity V0, in position
                                                                                   and velocity per particle, and the method's order (NULL: none,
                                                                                   integrators/adapt.c) */
  PetscErrorCode (*rollback)(Cloth); /* the method data back to before the last step, which the controller rejected (NULL: it keeps none) */
  PetscErrorCode (*history)(
    Cloth, Vec *, Vec *,
    PetscReal **);                  /* the state before the current one and the step from it (0: none), which checkpoints and repartitions carry (NULL: none) */
  PetscErrorCode (*destroy)(Cloth); /* frees cloth->data */
} ClothOps;

/* ---- the object ---- */

struct _p_Cloth {
  PETSCHEADER(ClothOps);
  void *data; /* the integrator's own (integrators/) */

  /* options */
  PetscReal         dt;
  PetscInt          steps;
  ClothShapeOptions shape;
  ClothMaterials    mat;
  ClothPinOptions   pins;
  ClothRunOptions   run;

  /* the mesh, and the distributed mesh a rank holds */
  ClothMesh         mesh;
  ClothLayout       layout;
  PetscInt          nlocal, nghost; /* owned particles, ghosts */
  PetscReal        *mass;           /* owned + ghosts */
  PetscBool        *pinned;         /* owned + ghosts */
  ClothLocalSprings springs;

  /* state: ghosted block vectors of positions and velocities, and forces on owned particles */
  Vec X, V, F;

  /* the phases' sub-objects */
  struct _ClothSplit   *split;   /* split/: the criterion's verdicts, rows, subregions */
  struct _ClothSystem  *system;  /* system/: the implicit system and its solves */
  struct _ClothNewton  *newton;  /* integrators/newton.c: Newton iterations on backward Euler */
  struct _ClothContact *contact; /* contact/: contact constraints inside the solve */
  struct _ClothBlowup  *blowup;  /* integrators/blowup.c: the energy scale and its check */
  struct _ClothAdapt   *adapt;   /* integrators/adapt.c: -hc_adapt_tol's substeps */
  struct _ClothOutput  *out;     /* io/: the output file */
  struct _ClothEffect  *effects; /* effects/: the list the scene names */

  /* run state */
  PetscReal  time;
  PetscInt   step;
  ClothStats stats;
  PetscBool  setupcalled;
  PetscBool  warned_options;
};

typedef struct _ClothEffect *ClothEffect;

/* the material of local spring s */
static inline const ClothSpringMaterial *ClothSpringMaterialOf(Cloth cloth, PetscInt s)
{
  const PetscInt r = cloth->springs.region[s];

  return r ? &cloth->mat.regions[r - 1].material[cloth->springs.family[s]] : &cloth->mat.family[cloth->springs.family[s]];
}

/* whether the integrator solves an implicit system */
static inline PetscBool ClothHasSystem(Cloth cloth)
{
  return (PetscBool)(cloth->ops->configureksp != NULL);
}

PETSC_INTERN PetscLogEvent CLOTH_Forces, CLOTH_Criterion, CLOTH_Subregions, CLOTH_Assembly, CLOTH_Solve, CLOTH_Ghost, CLOTH_Output, CLOTH_Step, CLOTH_Newton,
  CLOTH_Prealloc, CLOTH_SetUp, CLOTH_Partition, CLOTH_Distribute, CLOTH_Rebalance;

/* ---- options (options.c): each reads, checks and documents one option kind, and records its key ---- */

typedef enum {
  CLOTH_ANY,         /* any finite number */
  CLOTH_POSITIVE,    /* finite and > 0 */
  CLOTH_NONNEGATIVE, /* finite and >= 0 */
  CLOTH_UNCHECKED    /* as PETSc reads it (inf and nan included) */
} ClothRange;

PETSC_INTERN PetscErrorCode ClothOptionsReal(PetscOptionItems *, MPI_Comm, const char[], const char[], ClothRange, PetscReal *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsInt(PetscOptionItems *, MPI_Comm, const char[], const char[], PetscInt, PetscInt *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsBool(PetscOptionItems *, const char[], const char[], PetscBool *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsEList(PetscOptionItems *, const char[], const char[], const char *const *, PetscInt, PetscInt *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsString(PetscOptionItems *, const char[], const char[], char[], size_t, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsVec3(PetscOptionItems *, MPI_Comm, const char[], const char[], const char[], PetscReal[3], PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsIntArray(PetscOptionItems *, const char[], const char[], PetscInt[], PetscInt *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsRealArray(PetscOptionItems *, const char[], const char[], PetscReal[], PetscInt *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsStringArray(PetscOptionItems *, const char[], const char[], char *[], PetscInt *, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsRecordKey(const char[]);
PETSC_INTERN PetscErrorCode ClothOptionsRequire(PetscBool, const char[], ...);
PETSC_INTERN PetscErrorCode ClothOptionsCheck(MPI_Comm);
PETSC_INTERN PetscErrorCode ClothOptionsKnownKeys(PetscInt *, const char *const **);
PETSC_INTERN PetscErrorCode ClothOptionsFList(PetscOptionItems *, const char[], const char[], const char[], PetscFunctionList, char[], size_t, PetscBool *);
PETSC_INTERN PetscErrorCode ClothOptionsRecordValue(const char[], const char[], ...);
PETSC_INTERN PetscErrorCode ClothOptionsForgetValues(void);
PETSC_INTERN PetscErrorCode ClothOptionsValues(char **);
PETSC_INTERN PetscErrorCode ClothOptionsLoadValues(const char[]);
PETSC_INTERN PetscErrorCode ClothOptionsPrefixed(Cloth, const char[], char[], size_t);
PETSC_INTERN void           ClothOptionsForgetOrigins(void);
PETSC_INTERN void           ClothOptionsRecordOrigin(const char[], const char[], const char[]);

#endif
