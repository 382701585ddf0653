/* The Cloth object's life cycle: the package, create, options, set-up and destroy. The run loop is
   run.c, the viewer view.c; each phase's state is its sub-object's (docs/method.md). */
#include "cloth.h"
#include "model/model.h"
#include "parallel/parallel.h"
#include "split/split.h"
#include "system/system.h"
#include "contact/contact.h"
#include "integrators/integrators.h"
#include "effects/effect.h"
#include "io/io.h"
#include <unistd.h>

PetscClassId  CLOTH_CLASSID;
PetscLogStage CLOTH_StageFirst, CLOTH_StageSteps;
PetscLogEvent CLOTH_Forces, CLOTH_Criterion, CLOTH_Subregions, CLOTH_Assembly, CLOTH_Solve, CLOTH_Ghost, CLOTH_Output, CLOTH_Step, CLOTH_Newton, CLOTH_Prealloc,
  CLOTH_SetUp, CLOTH_Partition, CLOTH_Distribute, CLOTH_Rebalance;

const char *const        ClothSpringFamilies[]   = {"structural", "shear", "bending", "ClothSpringFamily", "CLOTH_", NULL};
static const char *const ClothOrient[]           = {"vertical", "horizontal", "ClothOrientation", "CLOTH_", NULL};
static const char *const ClothPinMotions[]       = {"linear", "twist", "ClothPinMotion", "CLOTH_PIN_", NULL};
static PetscBool         ClothPackageInitialized = PETSC_FALSE;

/*@C
  ClothInitializePackage - registers the Cloth class, its integrators and its log events; called by
  ClothCreate, once. The library never calls PetscInitialize itself, so Python can load it.
@*/
PetscErrorCode ClothInitializePackage(void)
{
  PetscFunctionBegin;
  if (ClothPackageInitialized) PetscFunctionReturn(0);
  ClothPackageInitialized = PETSC_TRUE;
  PetscCall(PetscClassIdRegister("Cloth", &CLOTH_CLASSID));
  PetscCall(ClothRegisterAll());
  PetscCall(ClothPCRegisterHCMCSOR());
  /* the first step builds the matrix and the solver: a stage of its own keeps it out of the steady state */
  PetscCall(PetscLogStageRegister("Cloth first step", &CLOTH_StageFirst));
  PetscCall(PetscLogStageRegister("Cloth steps", &CLOTH_StageSteps));
  PetscCall(PetscLogEventRegister("ClothStep", CLOTH_CLASSID, &CLOTH_Step));
  PetscCall(PetscLogEventRegister("ClothForces", CLOTH_CLASSID, &CLOTH_Forces));
  PetscCall(PetscLogEventRegister("ClothCriterion", CLOTH_CLASSID, &CLOTH_Criterion));
  PetscCall(PetscLogEventRegister("ClothSubregions", CLOTH_CLASSID, &CLOTH_Subregions));
  PetscCall(PetscLogEventRegister("ClothAssembly", CLOTH_CLASSID, &CLOTH_Assembly));
  PetscCall(PetscLogEventRegister("ClothPrealloc", CLOTH_CLASSID, &CLOTH_Prealloc));
  PetscCall(PetscLogEventRegister("ClothSetUp", CLOTH_CLASSID, &CLOTH_SetUp));
  PetscCall(PetscLogEventRegister("ClothPartition", CLOTH_CLASSID, &CLOTH_Partition));
  PetscCall(PetscLogEventRegister("ClothDistribute", CLOTH_CLASSID, &CLOTH_Distribute));
  PetscCall(PetscLogEventRegister("ClothRebalance", CLOTH_CLASSID, &CLOTH_Rebalance));
  PetscCall(PetscLogEventRegister("ClothSolve", CLOTH_CLASSID, &CLOTH_Solve));
  PetscCall(PetscLogEventRegister("ClothNewton", CLOTH_CLASSID, &CLOTH_Newton));
  PetscCall(PetscLogEventRegister("ClothGhostExch", CLOTH_CLASSID, &CLOTH_Ghost));
  PetscCall(PetscLogEventRegister("ClothOutput", CLOTH_CLASSID, &CLOTH_Output));
  PetscCall(PetscRegisterFinalize(ClothFinalizePackage));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothFinalizePackage(void)
{
  PetscFunctionBegin;
  PetscCall(ClothRegisterAllReset());
  PetscCall(ClothAdaptRegisterAllReset());
  ClothPackageInitialized = PETSC_FALSE;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothCreate(MPI_Comm comm, Cloth *cloth)
{
  Cloth c;

  PetscFunctionBegin;
  PetscValidPointer(cloth, 2);
  PetscCall(ClothInitializePackage());
  PetscCall(PetscHeaderCreate(c, CLOTH_CLASSID, "Cloth", "Mass-spring cloth", "Cloth", comm, ClothDestroy, ClothView));
  c->dt       = 1e-3;
  c->steps    = 2000;
  c->shape.nx = c->shape.ny = 32;
  c->shape.width = c->shape.height = 1.0;
  c->shape.density                 = 0.2;
  c->shape.initial_stretch         = 1.0;
  c->shape.merge_tolerance         = 1e-9;
  c->mat.family[CLOTH_STRUCTURAL]  = (ClothSpringMaterial){25.0, 250.0, 0.005};
  c->mat.family[CLOTH_SHEAR]       = (ClothSpringMaterial){10.0, 10.0, 0.005};
  c->mat.family[CLOTH_BENDING]     = (ClothSpringMaterial){0.5, 0.5, 0.005};
  c->mat.compression_ahead         = PETSC_TRUE;
  c->run.output_every              = 20;
  c->run.restart_step              = -1;
  /* a terminal, but not under mpiexec: Open MPI gives every rank a pseudo-terminal as stdout,
     even when the job's output goes to a file, and the line would fill batch logs */
  c->run.progress                  = (PetscBool)(isatty(STDOUT_FILENO) && !getenv("OMPI_COMM_WORLD_SIZE") && !getenv("PMI_RANK"));
  c->layout.reverse_forces         = PETSC_TRUE; /* measured faster than redundant (docs/distributed_bench.md) */
  PetscCall(PetscStrncpy(c->run.output, "hycloth.h5", sizeof(c->run.output)));
  PetscCall(PetscStrncpy(c->pins.names, "top_left,top_right", sizeof(c->pins.names)));
  PetscCall(ClothSplitCreate(&c->split));
  PetscCall(ClothSystemCreate(&c->system));
  PetscCall(ClothNewtonCreate(&c->newton));
  PetscCall(ClothContactCreate(&c->contact));
  PetscCall(ClothBlowupCreate(&c->blowup));
  PetscCall(ClothAdaptCreate(&c->adapt));
  PetscCall(ClothSetType(c, CLOTHHYBRID));
  *cloth = c;
  PetscFunctionReturn(0);
}

/* The grid, the mesh file and the initial state */
static PetscErrorCode ShapeSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm           comm   = PetscObjectComm((PetscObject)cloth);
  ClothShapeOptions *shape  = &cloth->shape;
  PetscInt           orient = shape->horizontal;
  PetscBool          set;

  PetscFunctionBegin;
  PetscCall(ClothOptionsString(PetscOptionsObject, "-hc_mesh",
                               "Mesh file of triangles and quads instead of the grid: Wavefront OBJ, or Gmsh .msh (ASCII 4.1 or 2.2) (docs/meshes.md)",
                               shape->mesh_file, sizeof(shape->mesh_file), &set));
  /* read only with a mesh file, so that a scene giving it without one is told so (model/scene.c) */
  if (shape->mesh_file[0])
    PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_mesh_merge_tolerance",
                               "Vertices of -hc_mesh closer than this fraction of the bounding-box diagonal are duplicates (rejected)", CLOTH_NONNEGATIVE,
                               &shape->merge_tolerance, NULL));
  else PetscCall(ClothOptionsRecordKey("-hc_mesh_merge_tolerance"));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_nx", "Grid particles along the width", PETSC_MIN_INT, &shape->nx, NULL));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_ny", "Grid particles along the height", PETSC_MIN_INT, &shape->ny, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_width", "Cloth width (m)", CLOTH_UNCHECKED, &shape->width, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_height", "Cloth height (m)", CLOTH_UNCHECKED, &shape->height, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_density", "Areal density (kg/m^2); each particle carries the area nearest to it", CLOTH_UNCHECKED,
                             &shape->density, NULL));
  PetscCall(
    ClothOptionsReal(PetscOptionsObject, comm, "-hc_mass", "Mass of every particle (kg); overrides -hc_density", CLOTH_UNCHECKED, &shape->particle_mass, &set));
  PetscCall(
    ClothOptionsRequire((PetscBool)(!set || shape->particle_mass > 0), "-hc_mass must be a finite positive number, not %g", (double)shape->particle_mass));
  PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_orientation", "Grid hanging in the x-z plane or lying in the x-y plane", ClothOrient, 2, &orient, NULL));
  shape->horizontal = (PetscBool)orient;
  PetscCall(
    ClothOptionsVec3(PetscOptionsObject, comm, "-hc_origin", "Position of particle (0,0), the top-left corner: x,y,z (m)", "x,y,z", shape->origin, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_initial_stretch", "Initial positions: the rest shape scaled by this factor about its centroid",
                             CLOTH_POSITIVE, &shape->initial_stretch, NULL));
  if (!shape->user_mesh && !shape->mesh_file[0]) { /* the grid's own options */
    PetscCall(ClothOptionsRequire((PetscBool)(shape->nx >= 2), "-hc_nx must be at least 2, not %" PetscInt_FMT, shape->nx));
    PetscCall(ClothOptionsRequire((PetscBool)(shape->ny >= 2), "-hc_ny must be at least 2, not %" PetscInt_FMT, shape->ny));
    PetscCall(ClothOptionsRequire((PetscBool)((PetscReal)shape->nx * shape->ny < PETSC_MAX_INT / 16),
                                  "-hc_nx %" PetscInt_FMT " x -hc_ny %" PetscInt_FMT " is too many particles for 32-bit indices", shape->nx, shape->ny));
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(shape->width) && shape->width > 0), "-hc_width must be a finite positive number, not %g",
                                  (double)shape->width));
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(shape->height) && shape->height > 0), "-hc_height must be a finite positive number, not %g",
                                  (double)shape->height));
  }
  if (!shape->user_mesh && shape->particle_mass <= 0)
    PetscCall(ClothOptionsRequire((PetscBool)(!PetscIsInfOrNanReal(shape->density) && shape->density > 0),
                                  "-hc_density must be a finite positive number, not %g", (double)shape->density));
  PetscFunctionReturn(0);
}

/* The cloth's materials (its regions' start from them) */
static PetscErrorCode MaterialsSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm             comm = PetscObjectComm((PetscObject)cloth);
  ClothSpringMaterial *m    = cloth->mat.family;
  PetscBool            set;

  PetscFunctionBegin;
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_ks", "Structural stretch stiffness (N/m)", CLOTH_POSITIVE, &m[CLOTH_STRUCTURAL].k, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_kc", "Structural compression stiffness (N/m)", CLOTH_POSITIVE, &m[CLOTH_STRUCTURAL].kc, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_kshear", "Shear spring stiffness (N/m)", CLOTH_NONNEGATIVE, &m[CLOTH_SHEAR].k, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_kbend", "Bending spring stiffness (N/m); 0 makes bending springs inert", CLOTH_NONNEGATIVE,
                             &m[CLOTH_BENDING].k, NULL));
  PetscCall(
    ClothOptionsReal(PetscOptionsObject, comm, "-hc_kd", "Damping coefficient along every spring (N s/m)", CLOTH_NONNEGATIVE, &m[CLOTH_STRUCTURAL].kd, &set));
  if (set) m[CLOTH_SHEAR].kd = m[CLOTH_BENDING].kd = m[CLOTH_STRUCTURAL].kd;
  m[CLOTH_SHEAR].kc   = m[CLOTH_SHEAR].k;
  m[CLOTH_BENDING].kc = m[CLOTH_BENDING].k;
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_compression_ahead",
                             "A stretched structural spring the step will compress gets the compressed Jacobian (ours; false runs the paper's step as written)",
                             &cloth->mat.compression_ahead, NULL));
  PetscCall(ClothRegionsSetFromOptions(PetscOptionsObject, cloth));
  PetscFunctionReturn(0);
}

static PetscErrorCode PinsSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm  comm = PetscObjectComm((PetscObject)cloth);
  PetscInt  pins[4096], npin = (PetscInt)PETSC_STATIC_ARRAY_LENGTH(pins), motion = (PetscInt)cloth->pins.motion;
  PetscBool set;

  PetscFunctionBegin;
  PetscCall(ClothOptionsString(PetscOptionsObject, "-hc_pins",
                               "Pinned particles by name: top_left, top_right, bottom_left, bottom_right, top, bottom, left, right, none", cloth->pins.names,
                               sizeof(cloth->pins.names), &set));
  cloth->pins.names_given = (PetscBool)(cloth->pins.names_given || set);
  /* the names are the grid's corners and edges: a mesh file or the caller's mesh pins by -hc_pin_indices only */
  if ((cloth->shape.mesh_file[0] || cloth->shape.user_mesh) && !cloth->pins.names_given)
    PetscCall(PetscStrncpy(cloth->pins.names, "none", sizeof(cloth->pins.names)));
  PetscCall(ClothOptionsVec3(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_pin_velocity",
                             "Velocity of every pinned particle vx,vy,vz (m/s): pins move on straight lines", "vx,vy,vz", cloth->pins.velocity, NULL));
  PetscCall(
    ClothOptionsEList(PetscOptionsObject, "-hc_pin_motion",
                      "How pins move: linear (at -hc_pin_velocity) or twist (each end's pins turn about the axis joining the ends, in opposite directions, "
                      "at -hc_pin_twist_rate, and move at -hc_pin_velocity)",
                      ClothPinMotions, 2, &motion, NULL));
  cloth->pins.motion = (ClothPinMotion)motion;
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_pin_twist_rate",
                             "Angular speed of each end's pins about the axis with -hc_pin_motion twist (rad/s)", CLOTH_UNCHECKED, &cloth->pins.twist_rate,
                             &set));
  PetscCall(ClothOptionsRequire((PetscBool)(!set || cloth->pins.motion == CLOTH_PIN_TWIST),
                                "-hc_pin_twist_rate %g turns the pins of -hc_pin_motion twist only, not of -hc_pin_motion linear",
                                (double)cloth->pins.twist_rate));
  PetscCall(ClothOptionsRequire((PetscBool)!PetscIsInfOrNanReal(cloth->pins.twist_rate), "-hc_pin_twist_rate must be a finite number (rad/s), not %g",
                                (double)cloth->pins.twist_rate));
  PetscCall(ClothOptionsIntArray(PetscOptionsObject, "-hc_pin_indices", "Pinned particles by input index", pins, &npin, &set));
  if (set) PetscCall(ClothSetPinned(cloth, npin, pins));
  PetscFunctionReturn(0);
}

/* What the run writes and prints */
static PetscErrorCode RunSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  ClothRunOptions *run  = &cloth->run;
  char             output[PETSC_MAX_PATH_LEN];
  PetscBool        set, none, checkpoint_every_set;

  PetscFunctionBegin;
  PetscCall(PetscStrncpy(output, run->output, sizeof(output)));
  PetscCall(ClothOptionsString(PetscOptionsObject, "-hc_output", "HDF5 output file (an XDMF file is written beside it); none for no output", output,
                               sizeof(output), NULL));
  PetscCall(PetscStrcmp(output, "none", &none));
  PetscCall(PetscStrncpy(run->output, none ? "" : output, sizeof(run->output)));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_output_every", "Write positions and velocities every K steps", 1, &run->output_every, NULL));
  PetscCall(ClothOptionsString(PetscOptionsObject, "-hc_checkpoint",
                               "Checkpoint file: the whole state, replaced atomically every -hc_checkpoint_every steps and at the end", run->checkpoint,
                               sizeof(run->checkpoint), &set));
  if (!run->checkpoint_every) run->checkpoint_every = run->output_every;
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_checkpoint_every", "Write the checkpoint every K steps (default: -hc_output_every)", 1,
                            &run->checkpoint_every, &checkpoint_every_set));
  if (!checkpoint_every_set) run->checkpoint_every = run->output_every;
  /* a checkpoint at an output step only: the output file then holds every step up to it, and a restart appends to it */
  PetscCall(ClothOptionsRequire((PetscBool)(!run->checkpoint[0] || !run->output[0] || run->checkpoint_every % run->output_every == 0),
                                "-hc_checkpoint_every %" PetscInt_FMT " must be a multiple of -hc_output_every %" PetscInt_FMT, run->checkpoint_every,
                                run->output_every));
  if (run->checkpoint[0] && run->output[0]) {
    PetscCall(PetscStrcmp(run->checkpoint, run->output, &set));
    PetscCall(ClothOptionsRequire((PetscBool)(!set), "-hc_checkpoint %s must not be the -hc_output file", run->checkpoint));
  }
  PetscCall(ClothOptionsString(PetscOptionsObject, "-hc_restart", "Resume from this checkpoint file (written by -hc_checkpoint) with the run's own options",
                               run->restart, sizeof(run->restart), &set));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_monitor", "Print a line per output step", &run->monitor, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_view", "Print the set-up", &run->view, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_progress",
                             "Keep a progress line with the time left on stdout (default: when stdout is a terminal and the run was not started by mpiexec)",
                             &run->progress, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_test_jacobian", "Check the effects' Jacobian blocks against finite differences at set-up",
                             &run->test_jacobian, NULL));
  PetscFunctionReturn(0);
}

/* How the cloth is shared among ranks */
static PetscErrorCode LayoutSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  const char *const modes[] = {"redundant", "reverse"}; /* index = reverse_forces */
  PetscInt          mode = cloth->layout.reverse_forces, part = cloth->layout.partitioner;

  PetscFunctionBegin;
  PetscCall(ClothOptionsEList(PetscOptionsObject, "-hc_ghost_forces",
                              "Springs across ranks: computed on both ranks (redundant), or once and the ghost share added back (reverse)", modes, 2, &mode,
                              NULL));
  cloth->layout.reverse_forces = (PetscBool)mode;
  PetscCall(
    ClothOptionsEList(PetscOptionsObject, "-hc_partition",
                      "How particles are shared among ranks: metis (on rank 0), metis_recursive, ptscotch (in parallel, MatPartitioning), grid (rectangles of the grid), contiguous (input order); default: metis on more than one rank",
                      ClothPartitioners, 6, &part, NULL));
  cloth->layout.partitioner = (ClothPartitioner)part;
  {
    const char *const weights[] = {"none", "implicit", "ClothPartitionWeights", "", NULL};
    PetscInt          w         = 1;

    PetscCall(
      ClothOptionsEList(PetscOptionsObject, "-hc_partition_weights",
                        "implicit: when the initial split leaves one rank 10% more implicit particles than the mean, partition again balancing them too "
                        "(metis, metis_recursive, ptscotch); none: by particles only",
                        weights, 2, &w, NULL));
    cloth->layout.weigh = (PetscBool)w;
  }
  PetscCall(
    ClothOptionsInt(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_rebalance",
                    "Every K steps, partition again weighing the step's implicit particles when they are imbalanced past -hc_rebalance_threshold (0: never)", 0,
                    &cloth->layout.rebalance_every, NULL));
  if (!cloth->layout.rebalance_threshold) cloth->layout.rebalance_threshold = 1.2;
  PetscCall(ClothOptionsReal(PetscOptionsObject, PetscObjectComm((PetscObject)cloth), "-hc_rebalance_threshold",
                             "-hc_rebalance: the largest rank's implicit particles over the mean that start a repartition", CLOTH_POSITIVE,
                             &cloth->layout.rebalance_threshold, NULL));
  PetscFunctionReturn(0);
}

/*@
  ClothSetFromOptions - reads the -hc_ options (listed by -help) and the effects the scene names

  Options Database Keys: see the option table in docs/options.md, or run with -help
@*/
PetscErrorCode ClothSetFromOptions(Cloth cloth)
{
  MPI_Comm  comm = PetscObjectComm((PetscObject)cloth);
  char      type[256];
  PetscBool set;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(ClothRegisterAll());
  PetscCall(ClothOptionsForgetValues()); /* the values recorded are this set-up's only */
  PetscCall(PetscStrncpy(type, ((PetscObject)cloth)->type_name, sizeof(type)));
  PetscObjectOptionsBegin((PetscObject)cloth);
  PetscCall(ClothOptionsFList(PetscOptionsObject, "-hc_integrator", "Time integrator", "ClothSetType", ClothList, type, sizeof(type), &set));
  if (set) PetscCall(ClothSetType(cloth, type));
  if (cloth->ops->setfromoptions) PetscCall(cloth->ops->setfromoptions(PetscOptionsObject, cloth));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_dt", "Time step h (s)", CLOTH_POSITIVE, &cloth->dt, NULL));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_steps", "Number of time steps", 1, &cloth->steps, NULL));
  PetscCall(ClothSplitSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(RunSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(ShapeSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(MaterialsSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(PinsSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(ClothSystemSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(ClothNewtonSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(ClothContactSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(ClothBlowupSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(ClothAdaptSetFromOptions(PetscOptionsObject, cloth));
  PetscCall(LayoutSetFromOptions(PetscOptionsObject, cloth));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(comm));

  PetscCall(ClothEffectsCreate(cloth)); /* the scene's effects afresh; the user forces stay */
  /* the values read, this cloth's own: another cloth may read its options before this one is set up */
  PetscCall(PetscFree(cloth->run.settings));
  PetscCall(ClothOptionsValues(&cloth->run.settings));
  PetscFunctionReturn(0);
}

/* The energies of the current state, its blow-up scale, and the state they are of */
PetscErrorCode ClothInitialEnergies(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothComputeEnergies(cloth, &cloth->stats.kinetic_energy, &cloth->stats.potential_energy));
  PetscCall(ClothBlowupSetUp(cloth));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &cloth->blowup->initial_state[0]));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &cloth->blowup->initial_state[1]));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSetUp(Cloth cloth)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  if (cloth->setupcalled) PetscFunctionReturn(0);
  PetscCall(ClothOptionsLoadValues(cloth->run.settings ? cloth->run.settings : "")); /* what its ClothSetFromOptions read */
  PetscCall(PetscLogEventBegin(CLOTH_SetUp, cloth, 0, 0, 0));
  if (cloth->shape.mesh_file[0]) PetscCall(ClothMeshCreateOBJ(cloth, cloth->shape.mesh_file, &cloth->mesh));
  else if (!cloth->shape.user_mesh) PetscCall(ClothMeshCreateGrid(cloth, &cloth->mesh));
  PetscCheck(cloth->mesh.np_global > 0, comm, PETSC_ERR_USER_INPUT, "The cloth has no particles");
  cloth->layout.np_global     = cloth->mesh.np_global;
  cloth->layout.nfaces_global = cloth->mesh.nfaces_global;
  cloth->layout.face_size     = cloth->mesh.face_size;
  PetscCall(ClothMeshCheckMasses(cloth, &cloth->mesh));
  PetscCall(ClothMeshApplyRegions(cloth, &cloth->mesh));
  PetscCall(ClothMeshApplyPins(cloth, &cloth->mesh));
  PetscCall(ClothMeshKeepBlock(cloth, &cloth->mesh)); /* from here on no rank holds the whole cloth */
  {
    PetscInt counts[CLOTH_NUM_FAMILIES + 1] = {0};

    for (PetscInt s = 0; s < cloth->mesh.ns; s++) counts[cloth->mesh.family[s]]++;
    for (PetscInt p = 0; p < cloth->mesh.np; p++) counts[CLOTH_NUM_FAMILIES] += cloth->mesh.pinned[p];
    PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, counts, CLOTH_NUM_FAMILIES + 1, MPIU_INT, MPI_SUM, comm));
    for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++) cloth->layout.counts[f] = counts[f];
    cloth->layout.npinned_global = counts[CLOTH_NUM_FAMILIES];
  }
  PetscCall(ClothDistribute(cloth, NULL));
  PetscCall(ClothSplitSetUp(cloth));
  PetscCall(ClothBalanceSetUp(cloth)); /* -hc_partition_weights */
  if (cloth->ops->setup) PetscCall(cloth->ops->setup(cloth));
  PetscCall(ClothSystemSetUp(cloth));
  PetscCall(ClothContactSetUp(cloth));
  PetscCall(ClothAdaptSetUp(cloth));
  PetscCall(ClothInitialEnergies(cloth));
  PetscCall(PetscLogEventEnd(CLOTH_SetUp, cloth, 0, 0, 0));
  /* the options this set-up used, as a checkpoint keeps them and a restart compares them */
  PetscCall(ClothOptionsRecordValue("-hc_integrator", "%s", ((PetscObject)cloth)->type_name));
  PetscCall(PetscFree(cloth->run.settings));
  PetscCall(ClothOptionsValues(&cloth->run.settings));
  if (cloth->run.restart[0]) PetscCall(ClothRestartRead(cloth));
  cloth->setupcalled = PETSC_TRUE;
  if (cloth->run.view) PetscCall(ClothView(cloth, PETSC_VIEWER_STDOUT_(comm)));
  if (cloth->run.test_jacobian) PetscCall(ClothEffectsTestJacobian(cloth));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothDestroy(Cloth *cloth)
{
  Cloth          c;
  PetscErrorCode ierr = 0;

  PetscFunctionBegin;
  if (!*cloth) PetscFunctionReturn(0);
  c = *cloth;
  PetscValidHeaderSpecific(c, CLOTH_CLASSID, 1);
  if (--((PetscObject)c)->refct > 0) {
    *cloth = NULL;
    PetscFunctionReturn(0);
  }
  /* after a failed run the file may fail to close too: everything else is freed all the same */
  if (c->out) ierr = ClothOutputClose(c, PETSC_FALSE);
  /* a checkpoint whose write failed is left open (its .tmp name tells it is not one): HDF5's
     collective flush at its close goes out of step between ranks whose writes failed differently,
     and hangs; the caller ends the run as a kill would (main.c) */
  if (!ierr && c->run.checkpoint_open)
    ierr = PetscError(PetscObjectComm((PetscObject)c), __LINE__, PETSC_FUNCTION_NAME, __FILE__, PETSC_ERR_FILE_WRITE, PETSC_ERROR_INITIAL,
                      "-hc_checkpoint %s: its write failed and the file is left open, so that closing it cannot hang the ranks", c->run.checkpoint);
  if (c->ops->destroy) PetscCall(c->ops->destroy(c));
  PetscCall(ClothMeshDestroy(&c->mesh));
  PetscCall(ClothDistributeReset(c));
  PetscCall(PetscFree(c->pins.indices));
  PetscCall(PetscFree(c->pins.twist.target));
  PetscCall(PetscFree(c->run.settings));
  PetscCall(ClothSplitDestroy(c));
  PetscCall(ClothSystemDestroy(&c->system));
  PetscCall(ClothNewtonDestroy(&c->newton));
  PetscCall(ClothContactDestroy(c));
  PetscCall(ClothBlowupDestroy(&c->blowup));
  PetscCall(ClothAdaptDestroy(&c->adapt));
  PetscCall(ClothEffectsDestroy(c));
  PetscCall(PetscHeaderDestroy(cloth));
  PetscCall(ierr);
  PetscFunctionReturn(0);
}
