/* The Cloth object: life cycle, options, the run loop and the monitor */
#include "clothimpl.h"
#include "effects/effect.h"
#include <unistd.h>

PetscClassId  CLOTH_CLASSID;
PetscLogStage CLOTH_StageFirst, CLOTH_StageSteps;
PetscLogEvent CLOTH_Forces, CLOTH_Criterion, CLOTH_Subregions, CLOTH_Assembly, CLOTH_Solve, CLOTH_Ghost, CLOTH_Output, CLOTH_Step, CLOTH_Newton;

const char *const ClothIntegrators[]     = {"explicit", "rk4", "implicit", "hybrid", "ClothIntegrator", "CLOTH_", NULL};
const char *const ClothSpringFamilies[]  = {"structural", "shear", "bending", "ClothSpringFamily", "CLOTH_", NULL};
static const char *const ClothKSPFail[]  = {"warn", "error", "ClothKSPFail", "CLOTH_KSP_FAIL_", NULL};
static const char *const ClothGuess[]    = {"zero", "explicit", "ClothGuess", "CLOTH_GUESS_", NULL};
static const char *const ClothOrient[]   = {"vertical", "horizontal", "ClothOrientation", "CLOTH_", NULL};
static PetscBool         ClothPackageInitialized = PETSC_FALSE;

/*@C
  ClothInitializePackage - registers the Cloth class and its log events; called by ClothCreate,
  once. The library never calls PetscInitialize itself, so Python can load it.
@*/
PetscErrorCode ClothInitializePackage(void)
{
  PetscFunctionBegin;
  if (ClothPackageInitialized) PetscFunctionReturn(0);
  ClothPackageInitialized = PETSC_TRUE;
  PetscCall(PetscClassIdRegister("Cloth", &CLOTH_CLASSID));
  /* the first step builds the matrix and the solver: a stage of its own keeps it out of the steady state */
  PetscCall(PetscLogStageRegister("Cloth first step", &CLOTH_StageFirst));
  PetscCall(PetscLogStageRegister("Cloth steps", &CLOTH_StageSteps));
  PetscCall(PetscLogEventRegister("ClothStep", CLOTH_CLASSID, &CLOTH_Step));
  PetscCall(PetscLogEventRegister("ClothForces", CLOTH_CLASSID, &CLOTH_Forces));
  PetscCall(PetscLogEventRegister("ClothCriterion", CLOTH_CLASSID, &CLOTH_Criterion));
  PetscCall(PetscLogEventRegister("ClothSubregions", CLOTH_CLASSID, &CLOTH_Subregions));
  PetscCall(PetscLogEventRegister("ClothAssembly", CLOTH_CLASSID, &CLOTH_Assembly));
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
  c->integrator      = CLOTH_HYBRID;
  c->dt              = 1e-3;
  c->steps           = 2000;
  c->threshold       = 0.2;
  c->nx = c->ny      = 32;
  c->width = c->height = 1.0;
  c->density         = 0.2;
  c->particle_mass   = 0;
  c->initial_stretch = 1.0;
  c->material[CLOTH_STRUCTURAL] = (ClothSpringMaterial){25.0, 250.0, 0.005};
  c->material[CLOTH_SHEAR]      = (ClothSpringMaterial){10.0, 10.0, 0.005};
  c->material[CLOTH_BENDING]    = (ClothSpringMaterial){0.5, 0.5, 0.005};
  c->output_every    = 20;
  c->restart_step    = -1;
  /* a terminal, but not under mpiexec: Open MPI gives every rank a pseudo-terminal as stdout,
     even when the job's output goes to a file, and the line would fill batch logs */
  c->progress = (PetscBool)(isatty(STDOUT_FILENO) && !getenv("OMPI_COMM_WORLD_SIZE") && !getenv("PMI_RANK"));
  c->ksp_fail_error  = PETSC_TRUE;
  c->explicit_guess  = PETSC_TRUE;
  c->newton_its      = 1;
  c->newton_rtol     = 1e-4;
  c->contact_solve   = PETSC_TRUE;
  c->contact_depth   = 0.1;
  c->aij_fill        = PETSC_TRUE;
  c->blowup_factor   = 10;
  c->reverse_forces  = PETSC_TRUE; /* measured faster than redundant (docs/distributed_bench.md) */
  PetscCall(PetscStrncpy(c->output, "hycloth.h5", sizeof(c->output)));
  PetscCall(PetscStrncpy(c->pin_names, "top_left,top_right", sizeof(c->pin_names)));
  *cloth = c;
  PetscFunctionReturn(0);
}

static PetscErrorCode CheckPositive(MPI_Comm comm, const char *opt, PetscReal value, PetscBool allow_zero)
{
  PetscFunctionBegin;
  PetscCheck(!PetscIsInfOrNanReal(value) && (value > 0 || (allow_zero && value == 0)), comm, PETSC_ERR_USER_INPUT, "%s must be a %s number, not %g", opt, allow_zero ? "finite non-negative" : "finite positive", (double)value);
  PetscFunctionReturn(0);
}

/*@
  ClothSetFromOptions - reads the -hc_ options (listed by -help) and the effects the scene names

  Options Database Keys: see the option table in docs/options.md, or run with -help
@*/
PetscErrorCode ClothSetFromOptions(Cloth cloth)
{
  MPI_Comm  comm = PetscObjectComm((PetscObject)cloth);
  PetscInt  fail = cloth->ksp_fail_error, guess = cloth->explicit_guess, orient = cloth->horizontal, n = 3, npin = 0;
  PetscBool set, flg, checkpoint_every_set;
  char      output[PETSC_MAX_PATH_LEN];
  PetscInt  pins[4096];

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(PetscStrncpy(output, cloth->output, sizeof(output)));
  PetscObjectOptionsBegin((PetscObject)cloth);
  PetscCall(PetscOptionsEnum("-hc_integrator", "Time integrator", "ClothSetIntegrator", ClothIntegrators, (PetscEnum)cloth->integrator, (PetscEnum *)&cloth->integrator, NULL));
  PetscCall(PetscOptionsReal("-hc_dt", "Time step h (s)", "ClothSetTimeStep", cloth->dt, &cloth->dt, NULL));
  PetscCall(PetscOptionsInt("-hc_steps", "Number of time steps", "ClothSetSteps", cloth->steps, &cloth->steps, NULL));
  PetscCall(PetscOptionsReal("-hc_hybrid_threshold", "Bound on kappa = (h/m)(k_s h + 2 k_d) below which a particle's springs are explicit", "", cloth->threshold, &cloth->threshold, NULL));
  PetscCall(PetscOptionsString("-hc_output", "HDF5 output file (an XDMF file is written beside it); none for no output", "", output, output, sizeof(output), NULL));
  PetscCall(PetscOptionsInt("-hc_output_every", "Write positions and velocities every K steps", "", cloth->output_every, &cloth->output_every, NULL));
  PetscCall(PetscOptionsString("-hc_checkpoint", "Checkpoint file: the whole state, replaced atomically every -hc_checkpoint_every steps and at the end", "", cloth->checkpoint, cloth->checkpoint, sizeof(cloth->checkpoint), &set));
  PetscCheck(!set || cloth->checkpoint[0], comm, PETSC_ERR_USER_INPUT, "-hc_checkpoint needs a file name");
  PetscCall(PetscOptionsInt("-hc_checkpoint_every", "Write the checkpoint every K steps (default: -hc_output_every)", "", cloth->checkpoint_every, &cloth->checkpoint_every, &checkpoint_every_set));
  PetscCall(PetscOptionsString("-hc_restart", "Resume from this checkpoint file (written by -hc_checkpoint) with the run's own options", "", cloth->restart, cloth->restart, sizeof(cloth->restart), &set));
  PetscCheck(!set || cloth->restart[0], comm, PETSC_ERR_USER_INPUT, "-hc_restart needs a file name (a checkpoint written by -hc_checkpoint)");
  PetscCall(PetscOptionsString("-hc_mesh", "Wavefront OBJ file of triangles and quads, instead of the grid (docs/meshes.md)", "", cloth->mesh_file, cloth->mesh_file, sizeof(cloth->mesh_file), &set));
  PetscCheck(!set || cloth->mesh_file[0], comm, PETSC_ERR_USER_INPUT, "-hc_mesh needs a file name (a Wavefront OBJ file)");
  PetscCall(PetscOptionsInt("-hc_nx", "Grid particles along the width", "", cloth->nx, &cloth->nx, NULL));
  PetscCall(PetscOptionsInt("-hc_ny", "Grid particles along the height", "", cloth->ny, &cloth->ny, NULL));
  PetscCall(PetscOptionsReal("-hc_width", "Cloth width (m)", "", cloth->width, &cloth->width, NULL));
  PetscCall(PetscOptionsReal("-hc_height", "Cloth height (m)", "", cloth->height, &cloth->height, NULL));
  PetscCall(PetscOptionsReal("-hc_density", "Areal density (kg/m^2); each particle carries the area nearest to it", "", cloth->density, &cloth->density, NULL));
  PetscCall(PetscOptionsReal("-hc_mass", "Mass of every particle (kg); overrides -hc_density", "", cloth->particle_mass, &cloth->particle_mass, &set));
  PetscCheck(!set || cloth->particle_mass > 0, comm, PETSC_ERR_USER_INPUT, "-hc_mass must be a finite positive number, not %g", (double)cloth->particle_mass);
  PetscCall(PetscOptionsEList("-hc_orientation", "Grid hanging in the x-z plane or lying in the x-y plane", "", ClothOrient, 2, ClothOrient[orient], &orient, NULL));
  cloth->horizontal = (PetscBool)orient;
  PetscCall(PetscOptionsRealArray("-hc_origin", "Position of particle (0,0), the top-left corner: x,y,z (m)", "", cloth->origin, &n, &set));
  PetscCheck(!set || n == 3, comm, PETSC_ERR_USER_INPUT, "-hc_origin takes 3 values x,y,z, not %" PetscInt_FMT, n);
  PetscCall(PetscOptionsReal("-hc_initial_stretch", "Initial positions: the rest shape scaled by this factor about its centroid", "", cloth->initial_stretch, &cloth->initial_stretch, NULL));
  PetscCall(PetscOptionsReal("-hc_ks", "Structural stretch stiffness (N/m)", "", cloth->material[CLOTH_STRUCTURAL].k, &cloth->material[CLOTH_STRUCTURAL].k, NULL));
  PetscCall(PetscOptionsReal("-hc_kc", "Structural compression stiffness (N/m)", "", cloth->material[CLOTH_STRUCTURAL].kc, &cloth->material[CLOTH_STRUCTURAL].kc, NULL));
  PetscCall(PetscOptionsReal("-hc_kshear", "Shear spring stiffness (N/m)", "", cloth->material[CLOTH_SHEAR].k, &cloth->material[CLOTH_SHEAR].k, NULL));
  PetscCall(PetscOptionsReal("-hc_kbend", "Bending spring stiffness (N/m); 0 makes bending springs inert", "", cloth->material[CLOTH_BENDING].k, &cloth->material[CLOTH_BENDING].k, NULL));
  PetscCall(PetscOptionsReal("-hc_kd", "Damping coefficient along every spring (N s/m)", "", cloth->material[CLOTH_STRUCTURAL].kd, &cloth->material[CLOTH_STRUCTURAL].kd, &set));
  if (set) cloth->material[CLOTH_SHEAR].kd = cloth->material[CLOTH_BENDING].kd = cloth->material[CLOTH_STRUCTURAL].kd;
  PetscCall(ClothRegionsSetFromOptions(PetscOptionsObject, cloth)); /* they start from the cloth's material */
  PetscCall(PetscOptionsString("-hc_pins", "Pinned particles by name: top_left, top_right, bottom_left, bottom_right, top, bottom, left, right, none", "", cloth->pin_names, cloth->pin_names, sizeof(cloth->pin_names), &set));
  /* the names are the grid's corners and edges: a mesh file pins by -hc_pin_indices only */
  if (cloth->mesh_file[0] && !set) PetscCall(PetscStrncpy(cloth->pin_names, "none", sizeof(cloth->pin_names)));
  npin = (PetscInt)PETSC_STATIC_ARRAY_LENGTH(pins);
  n = 3;
  PetscCall(PetscOptionsRealArray("-hc_pin_velocity", "Velocity of every pinned particle vx,vy,vz (m/s): pins move on straight lines", "", cloth->pin_velocity, &n, &set));
  PetscCheck(!set || n == 3, comm, PETSC_ERR_USER_INPUT, "-hc_pin_velocity takes 3 values vx,vy,vz, not %" PetscInt_FMT, n);
  for (PetscInt c = 0; c < 3; c++) PetscCheck(!PetscIsInfOrNanReal(cloth->pin_velocity[c]), comm, PETSC_ERR_USER_INPUT, "-hc_pin_velocity: component %" PetscInt_FMT " is not finite", c);
  PetscCall(PetscOptionsIntArray("-hc_pin_indices", "Pinned particles by input index", "", pins, &npin, &set));
  if (set) {
    PetscCall(PetscFree(cloth->pin_indices));
    PetscCall(PetscMalloc1(npin, &cloth->pin_indices));
    PetscCall(PetscArraycpy(cloth->pin_indices, pins, npin));
    cloth->npin_indices = npin;
  }
  PetscCall(PetscOptionsEList("-hc_ksp_fail", "When the linear solve fails: stop with an error, or warn and go on", "", ClothKSPFail, 2, ClothKSPFail[fail], &fail, NULL));
  cloth->ksp_fail_error = (PetscBool)fail;
  {
    const char *const modes[] = {"none", "cg"};
    PetscInt          mode    = cloth->integrator == CLOTH_HYBRID;

    PetscCall(PetscOptionsEList("-hc_ksp_fallback", "A linear solve that fails is taken on by CG with symmetric SOR (cg, the hybrid's default) or not (none, the implicit's)", "", modes, 2, modes[mode], &mode, NULL));
    cloth->ksp_fallback = (PetscBool)mode;
  }
  PetscCall(PetscOptionsEList("-hc_initial_guess", "Initial guess of the linear solve: explicit (h M^-1 f, the paper's) or zero", "", ClothGuess, 2, ClothGuess[guess], &guess, NULL));
  cloth->explicit_guess = (PetscBool)guess;
  PetscCall(PetscOptionsInt("-hc_newton_its", "Linearisations of each implicit step: 1 is the paper's semi-implicit step; more are Newton iterations on backward Euler (docs/stability.md)", "", cloth->newton_its, &cloth->newton_its, NULL));
  PetscCheck(cloth->newton_its >= 1, comm, PETSC_ERR_USER_INPUT, "-hc_newton_its must be at least 1, not %" PetscInt_FMT, cloth->newton_its);
  PetscCall(PetscOptionsReal("-hc_newton_rtol", "Newton iterations stop when the backward Euler residual is below this fraction of |h f| + |M v|", "", cloth->newton_rtol, &cloth->newton_rtol, NULL));
  PetscCall(CheckPositive(comm, "-hc_newton_rtol", cloth->newton_rtol, PETSC_TRUE));
  {
    const char *const modes[] = {"project", "solve"};
    PetscInt          mode    = cloth->contact_solve;

    PetscCall(PetscOptionsEList("-hc_contact", "Colliders with implicit or hybrid: solve (particles the step would take inside are held on the surface within the implicit solve) or project (pushed out after the step)", "", modes, 2, modes[mode], &mode, NULL));
    cloth->contact_solve = (PetscBool)mode;
  }
  PetscCall(PetscOptionsReal("-hc_contact_depth", "With -hc_contact solve: solve the step again with its contacts only when a particle would end deeper inside a collider than this fraction of its shortest spring (0: whenever one enters)", "", cloth->contact_depth, &cloth->contact_depth, NULL));
  PetscCall(CheckPositive(comm, "-hc_contact_depth", cloth->contact_depth, PETSC_TRUE));
  PetscCall(PetscOptionsBool("-hc_monitor", "Print a line per output step", "", cloth->monitor, &cloth->monitor, NULL));
  PetscCall(PetscOptionsBool("-hc_view", "Print the set-up", "ClothView", cloth->view, &cloth->view, NULL));
  PetscCall(PetscOptionsBool("-hc_progress", "Keep a progress line with the time left on stdout (default: when stdout is a terminal and the run was not started by mpiexec)", "", cloth->progress, &cloth->progress, NULL));
  PetscCall(PetscOptionsReal("-hc_blowup_factor", "Stop when the kinetic energy exceeds this many times the cloth's energy scale (docs/options.md)", "", cloth->blowup_factor, &cloth->blowup_factor, NULL));
  PetscCall(PetscOptionsBool("-hc_test_jacobian", "Check the effects' Jacobian blocks against finite differences at set-up", "", cloth->test_jacobian, &cloth->test_jacobian, NULL));
  PetscCall(PetscOptionsBool("-hc_aij_fill", "Refill an AIJ matrix's values in place while its pattern holds, instead of MatSetValuesBlocked", "", cloth->aij_fill, &cloth->aij_fill, NULL));
  PetscCall(PetscOptionsBool("-hc_system_all_rows", "Put every free particle into the linear system, explicit ones as diagonal rows (to measure what leaving them out saves)", "", cloth->all_rows, &cloth->all_rows, NULL));
  {
    const char *const modes[] = {"global", "local"};
    PetscInt          mode    = cloth->local_solve;

    PetscCall(PetscOptionsEList("-hc_subregion_solve", "global: one KSP over every implicit row; local: subregions inside one rank solved there without communication, the rest by one KSP", "", modes, 2, modes[mode], &mode, NULL));
    cloth->local_solve = (PetscBool)mode;
  }
  {
    const char *const modes[] = {"redundant", "reverse"}; /* index = reverse_forces */
    PetscInt          mode    = cloth->reverse_forces;

    PetscCall(PetscOptionsEList("-hc_ghost_forces", "Springs across ranks: computed on both ranks (redundant), or once and the ghost share added back (reverse)", "", modes, 2, modes[mode], &mode, NULL));
    cloth->reverse_forces = (PetscBool)mode;
  }
  PetscCall(PetscOptionsEnum("-hc_partition", "How particles are shared among ranks (default: metis on more than one rank)", "", ClothPartitioners, (PetscEnum)cloth->partitioner, (PetscEnum *)&cloth->partitioner, NULL));
  PetscOptionsEnd();

  PetscCall(PetscStrcmp(output, "none", &flg));
  PetscCall(PetscStrncpy(cloth->output, flg ? "" : output, sizeof(cloth->output)));
  PetscCall(CheckPositive(comm, "-hc_dt", cloth->dt, PETSC_FALSE));
  PetscCheck(cloth->steps > 0, comm, PETSC_ERR_USER_INPUT, "-hc_steps must be positive, not %" PetscInt_FMT, cloth->steps);
  PetscCheck(cloth->output_every > 0, comm, PETSC_ERR_USER_INPUT, "-hc_output_every must be positive, not %" PetscInt_FMT, cloth->output_every);
  if (!checkpoint_every_set) cloth->checkpoint_every = cloth->output_every;
  PetscCheck(cloth->checkpoint_every > 0, comm, PETSC_ERR_USER_INPUT, "-hc_checkpoint_every must be positive, not %" PetscInt_FMT, cloth->checkpoint_every);
  /* a checkpoint at an output step only: the output file then holds every step up to it, and a restart appends to it */
  PetscCheck(!cloth->checkpoint[0] || !cloth->output[0] || cloth->checkpoint_every % cloth->output_every == 0, comm, PETSC_ERR_USER_INPUT, "-hc_checkpoint_every %" PetscInt_FMT " must be a multiple of -hc_output_every %" PetscInt_FMT, cloth->checkpoint_every, cloth->output_every);
  if (cloth->checkpoint[0] && cloth->output[0]) {
    PetscCall(PetscStrcmp(cloth->checkpoint, cloth->output, &flg));
    PetscCheck(!flg, comm, PETSC_ERR_USER_INPUT, "-hc_checkpoint %s must not be the -hc_output file", cloth->checkpoint);
  }
  PetscCall(CheckPositive(comm, "-hc_hybrid_threshold", cloth->threshold, PETSC_TRUE));
  if (!cloth->user_mesh && !cloth->mesh_file[0]) { /* the grid's own options */
    PetscCheck(cloth->nx >= 2, comm, PETSC_ERR_USER_INPUT, "-hc_nx must be at least 2, not %" PetscInt_FMT, cloth->nx);
    PetscCheck(cloth->ny >= 2, comm, PETSC_ERR_USER_INPUT, "-hc_ny must be at least 2, not %" PetscInt_FMT, cloth->ny);
    PetscCheck((PetscReal)cloth->nx * cloth->ny < PETSC_MAX_INT / 16, comm, PETSC_ERR_USER_INPUT, "-hc_nx %" PetscInt_FMT " x -hc_ny %" PetscInt_FMT " is too many particles for 32-bit indices", cloth->nx, cloth->ny);
    PetscCall(CheckPositive(comm, "-hc_width", cloth->width, PETSC_FALSE));
    PetscCall(CheckPositive(comm, "-hc_height", cloth->height, PETSC_FALSE));
  }
  if (!cloth->user_mesh && cloth->particle_mass <= 0) PetscCall(CheckPositive(comm, "-hc_density", cloth->density, PETSC_FALSE));
  PetscCall(CheckPositive(comm, "-hc_initial_stretch", cloth->initial_stretch, PETSC_FALSE));
  PetscCall(CheckPositive(comm, "-hc_blowup_factor", cloth->blowup_factor, PETSC_FALSE));
  for (PetscInt c = 0; c < 3; c++) PetscCheck(!PetscIsInfOrNanReal(cloth->origin[c]), comm, PETSC_ERR_USER_INPUT, "-hc_origin: component %" PetscInt_FMT " is not finite", c);
  PetscCall(CheckPositive(comm, "-hc_ks", cloth->material[CLOTH_STRUCTURAL].k, PETSC_FALSE));
  PetscCall(CheckPositive(comm, "-hc_kc", cloth->material[CLOTH_STRUCTURAL].kc, PETSC_FALSE));
  PetscCall(CheckPositive(comm, "-hc_kshear", cloth->material[CLOTH_SHEAR].k, PETSC_TRUE));
  PetscCall(CheckPositive(comm, "-hc_kbend", cloth->material[CLOTH_BENDING].k, PETSC_TRUE));
  PetscCall(CheckPositive(comm, "-hc_kd", cloth->material[CLOTH_STRUCTURAL].kd, PETSC_TRUE));
  cloth->material[CLOTH_SHEAR].kc   = cloth->material[CLOTH_SHEAR].k;
  cloth->material[CLOTH_BENDING].kc = cloth->material[CLOTH_BENDING].k;

  PetscCall(ClothEffectsDestroy(cloth));
  PetscCall(ClothEffectsCreate(cloth));
  PetscFunctionReturn(0);
}

/* The energies of the current state, its blow-up scale, and the state they are of */
static PetscErrorCode InitialEnergies(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothComputeEnergies(cloth, &cloth->stats.kinetic_energy, &cloth->stats.potential_energy));
  PetscCall(ClothBlowupSetUp(cloth));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &cloth->initial_state[0]));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &cloth->initial_state[1]));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothSetUp(Cloth cloth)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  PetscMPIInt rank;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  if (cloth->setupcalled) PetscFunctionReturn(0);
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (cloth->mesh_file[0]) PetscCall(ClothMeshCreateOBJ(cloth, cloth->mesh_file, &cloth->mesh));
  else if (!cloth->user_mesh) PetscCall(ClothMeshCreateGrid(cloth, &cloth->mesh));
  PetscCheck(cloth->mesh.np > 0, comm, PETSC_ERR_USER_INPUT, "The cloth has no particles");
  cloth->np_global     = cloth->mesh.np;
  cloth->nfaces_global = cloth->mesh.nfaces;
  cloth->face_size     = cloth->mesh.face_size;
  for (PetscInt p = 0; p < cloth->mesh.np; p++) PetscCall(CheckPositive(comm, "particle mass", cloth->mesh.mass[p], PETSC_FALSE));
  PetscCall(ClothMeshApplyRegions(cloth, &cloth->mesh));
  PetscCall(ClothMeshApplyPins(cloth, &cloth->mesh));
  cloth->npinned_global = 0;
  for (PetscInt p = 0; p < cloth->mesh.np; p++) cloth->npinned_global += cloth->mesh.pinned[p];
  for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++) cloth->counts[f] = 0;
  for (PetscInt s = 0; s < cloth->mesh.ns; s++) cloth->counts[cloth->mesh.family[s]]++;
  PetscCall(ClothDistribute(cloth));
  PetscCall(VecDuplicate(cloth->X, &cloth->Xs));
  PetscCall(VecDuplicate(cloth->X, &cloth->Vs));
  PetscCall(VecDuplicate(cloth->F, &cloth->Kx));
  PetscCall(VecDuplicate(cloth->F, &cloth->Kv));
  PetscCall(PetscMalloc4(cloth->nlocal, &cloth->kappa, cloth->nlocal + cloth->nghost, &cloth->row, cloth->springs.n, &cloth->implicit_prev, cloth->nlocal + cloth->nghost, &cloth->implicit_particle));
  PetscCall(PetscCalloc1(cloth->nlocal, &cloth->crossing));
  for (PetscInt l = 0; l < cloth->nlocal + cloth->nghost; l++) cloth->implicit_particle[l] = PETSC_FALSE;
  for (PetscInt l = 0; l < cloth->nlocal; l++) cloth->kappa[l] = 0;
  for (PetscInt s = 0; s < cloth->springs.n; s++) cloth->implicit_prev[s] = PETSC_FALSE;
  if (cloth->integrator == CLOTH_IMPLICIT || cloth->integrator == CLOTH_HYBRID) PetscCall(ClothSystemCreateKSP(cloth));
  PetscCall(ClothContactSetUp(cloth));
  /* rank 0 keeps the whole mesh for the output file */
  if (rank) PetscCall(ClothMeshDestroy(&cloth->mesh));
  PetscCall(InitialEnergies(cloth));
  if (cloth->restart[0]) PetscCall(ClothRestartRead(cloth));
  cloth->setupcalled = PETSC_TRUE;
  if (cloth->view) PetscCall(ClothView(cloth, PETSC_VIEWER_STDOUT_(comm)));
  if (cloth->test_jacobian) PetscCall(ClothEffectsTestJacobian(cloth));
  PetscFunctionReturn(0);
}

/* A state changed before the first step (through ClothGetPositions/ClothGetVelocities, as Python
   does) is the run's initial state: its energies go into the output's initial attributes and the
   blow-up detection's scale, as the state at set-up's did */
static PetscErrorCode InitialStateChanged(Cloth cloth)
{
  PetscObjectState x, v;

  PetscFunctionBegin;
  if (cloth->step || cloth->restart[0]) PetscFunctionReturn(0);
  PetscCall(PetscObjectStateGet((PetscObject)cloth->X, &x));
  PetscCall(PetscObjectStateGet((PetscObject)cloth->V, &v));
  if (x != cloth->initial_state[0] || v != cloth->initial_state[1]) PetscCall(InitialEnergies(cloth));
  PetscFunctionReturn(0);
}

/*@
  ClothStep - advances the cloth by one time step of the chosen integrator and fills its stats
@*/
PetscErrorCode ClothStep(Cloth cloth)
{
  PetscLogDouble t0, t1;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(ClothSetUp(cloth));
  PetscCall(InitialStateChanged(cloth));
  PetscCall(PetscTime(&t0));
  PetscCall(PetscLogEventBegin(CLOTH_Step, cloth, 0, 0, 0));
  cloth->stats.implicit_particles = 0;
  cloth->stats.subregions         = 0;
  cloth->stats.largest_subregion  = 0;
  cloth->stats.crossing_subregions = 0;
  cloth->stats.ksp_iterations     = 0;
  cloth->stats.ksp_residual       = 0;
  cloth->stats.ksp_reason         = KSP_CONVERGED_ITERATING;
  cloth->stats.newton_iterations  = 0;
  cloth->stats.newton_residual    = 0;
  cloth->stats.contacts           = 0;
  cloth->stats.ksp_fallbacks      = 0;
  if (cloth->integrator == CLOTH_RK4) PetscCall(ClothStepRK4(cloth));
  else PetscCall(ClothStepEuler(cloth));
  PetscCall(ClothEffectsConstrain(cloth));
  cloth->step++;
  cloth->time = cloth->step * cloth->dt;
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothComputeEnergies(cloth, &cloth->stats.kinetic_energy, &cloth->stats.potential_energy));
  PetscCall(PetscLogEventEnd(CLOTH_Step, cloth, 0, 0, 0));
  PetscCall(PetscTime(&t1));
  cloth->stats.step         = cloth->step;
  cloth->stats.time         = cloth->time;
  cloth->stats.wall_seconds = t1 - t0;
  PetscCall(ClothBlowupCheck(cloth));
  PetscFunctionReturn(0);
}

/* Options given but never read, after the first step (by then every solver has read its own) */
static PetscErrorCode WarnUnusedOptions(Cloth cloth)
{
  PetscInt  n;
  char    **names, **values;

  PetscFunctionBegin;
  PetscCall(PetscOptionsLeftGet(NULL, &n, &names, &values));
  for (PetscInt i = 0; i < n; i++) {
    PetscBool finalize_only;

    /* read only at PetscFinalize */
    PetscCall(PetscStrInList(names[i], "options_left,malloc_dump,malloc_debug,objects_dump,memory_view,log_view,log_view_memory", ',', &finalize_only));
    if (!finalize_only) PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "WARNING: option -%s%s%s was set but never used: misspelled, or not for this scene?\n", names[i], values[i] ? " " : "", values[i] ? values[i] : ""));
  }
  PetscCall(PetscOptionsLeftRestore(NULL, &n, &names, &values));
  PetscFunctionReturn(0);
}

/* `first`: the step this run started from (not 0 after -hc_restart), for the time left */
static PetscErrorCode Monitor(Cloth cloth, PetscLogDouble start, PetscInt first)
{
  const ClothStats *s = &cloth->stats;
  PetscLogDouble    now;
  PetscReal         elapsed, left;
  const PetscInt    nfree = cloth->np_global - cloth->npinned_global;

  PetscFunctionBegin;
  PetscCall(PetscTime(&now));
  elapsed = now - start;
  left    = elapsed / (cloth->step - first) * (cloth->steps - cloth->step);
  PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "%6" PetscInt_FMT " t %.4f E %.6e (K %.3e U %.6e) implicit %" PetscInt_FMT " (%.1f%%) subregions %" PetscInt_FMT " (largest %" PetscInt_FMT ", %" PetscInt_FMT " across ranks) KSP %" PetscInt_FMT " %s res %.2e | %.1f s, %.1f s left\n", s->step, (double)s->time, (double)(s->kinetic_energy + s->potential_energy), (double)s->kinetic_energy, (double)s->potential_energy, s->implicit_particles, 100.0 * s->implicit_particles / PetscMax(1, nfree), s->subregions, s->largest_subregion, s->crossing_subregions, s->ksp_iterations, s->ksp_reason ? KSPConvergedReasons[s->ksp_reason] : "-", (double)s->ksp_residual, elapsed, left));
  PetscFunctionReturn(0);
}

static PetscErrorCode RunSteps(Cloth cloth)
{
  PetscLogDouble start, last = 0, now;
  PetscMPIInt    rank;
  PetscBool      tty;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)cloth), &rank));
  tty = (PetscBool)(!rank && cloth->progress && !cloth->monitor);
  PetscCall(PetscTime(&start));
  for (PetscInt first = cloth->step, k = first; k < cloth->steps; k++) {
    if (k == first) PetscCall(PetscLogStagePush(CLOTH_StageFirst));
    else if (k == first + 1) PetscCall(PetscLogStagePush(CLOTH_StageSteps));
    PetscCall(ClothStep(cloth));
    if (!cloth->warned_options) {
      PetscCall(WarnUnusedOptions(cloth));
      cloth->warned_options = PETSC_TRUE;
    }
    if (cloth->out) PetscCall(ClothOutputStats(cloth));
    if (cloth->step % cloth->output_every == 0 || cloth->step == cloth->steps) {
      if (cloth->out) PetscCall(ClothOutputStep(cloth));
      if (cloth->monitor) PetscCall(Monitor(cloth, start, first));
    }
    /* after the output step: the output file then holds every step the checkpoint has seen */
    if (cloth->checkpoint[0] && (cloth->step % cloth->checkpoint_every == 0 || cloth->step == cloth->steps)) PetscCall(ClothCheckpointWrite(cloth));
    PetscCall(PetscTime(&now));
    if (tty && (now - last > 0.5 || cloth->step == cloth->steps)) {
      const PetscReal left = (now - start) / (cloth->step - first) * (cloth->steps - cloth->step);

      printf("\rstep %" PetscInt_FMT "/%" PetscInt_FMT "  t %.3f  %.0f s elapsed, %.0f s left   ", cloth->step, cloth->steps, (double)cloth->time, now - start, (double)left);
      if (cloth->step == cloth->steps) printf("\n");
      fflush(stdout);
      last = now;
    }
    if (k == first || k == cloth->steps - 1) PetscCall(PetscLogStagePop());
  }
  PetscFunctionReturn(0);
}

/*@
  ClothRun - runs -hc_steps steps, writing output every -hc_output_every steps. The output file
  is marked complete only when the run ends well. A run that fails leaves the file as it was after
  its last output step (flushed, marked incomplete): closing it here would be collective HDF5 work
  while PETSc's error handler may be holding the other ranks, so ClothDestroy closes it.
@*/
PetscErrorCode ClothRun(Cloth cloth)
{
  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  PetscCall(ClothSetUp(cloth));
  PetscCall(InitialStateChanged(cloth));
  if (cloth->output[0]) PetscCall(ClothOutputOpen(cloth));
  PetscCall(RunSteps(cloth));
  if (cloth->out) PetscCall(ClothOutputClose(cloth, PETSC_TRUE));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothView(Cloth cloth, PetscViewer viewer)
{
  PetscBool   ascii;
  PetscMPIInt size;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  if (!viewer) PetscCall(PetscViewerASCIIGetStdout(PetscObjectComm((PetscObject)cloth), &viewer));
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &ascii));
  if (!ascii) PetscFunctionReturn(0);
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)cloth), &size));
  PetscCall(PetscObjectPrintClassNamePrefixType((PetscObject)cloth, viewer));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "integrator %s, dt %g, %" PetscInt_FMT " steps, hybrid threshold %g\n", ClothIntegrators[cloth->integrator], (double)cloth->dt, cloth->steps, (double)cloth->threshold));
  PetscCall(PetscViewerASCIIPrintf(viewer, "particles %" PetscInt_FMT " (%" PetscInt_FMT " pinned) on %d ranks; springs structural %" PetscInt_FMT ", shear %" PetscInt_FMT ", bending %" PetscInt_FMT "\n", cloth->np_global, cloth->npinned_global, size, cloth->counts[0], cloth->counts[1], cloth->counts[2]));
  if (cloth->setupcalled) PetscCall(PetscViewerASCIIPrintf(viewer, "partition %s: edge cut %" PetscInt_FMT " springs (%.2f%%), load imbalance %.3f\n", ClothPartitioners[cloth->partitioner], cloth->edge_cut, 100.0 * cloth->edge_cut / PetscMax(1, cloth->counts[0] + cloth->counts[1] + cloth->counts[2]), (double)cloth->load_imbalance));
  for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++) PetscCall(PetscViewerASCIIPrintf(viewer, "%s: k %g, kc %g, kd %g\n", ClothSpringFamilies[f], (double)cloth->material[f].k, (double)cloth->material[f].kc, (double)cloth->material[f].kd));
  PetscCall(PetscViewerASCIIPrintf(viewer, "effects:"));
  PetscCall(PetscViewerASCIIUseTabs(viewer, PETSC_FALSE));
  if (!cloth->effects) PetscCall(PetscViewerASCIIPrintf(viewer, " none"));
  for (ClothEffect e = cloth->effects; e; e = e->next) PetscCall(PetscViewerASCIIPrintf(viewer, " %s", e->name));
  PetscCall(PetscViewerASCIIPrintf(viewer, "\n"));
  PetscCall(PetscViewerASCIIUseTabs(viewer, PETSC_TRUE));
  PetscCall(PetscViewerASCIIPrintf(viewer, "output: %s\n", cloth->output[0] ? cloth->output : "none"));
  if (cloth->ksp) {
    PetscBool colliders;
    char      newton[128] = "one linearisation (the paper's)";

    PetscCall(ClothEffectsHaveColliders(cloth, &colliders));
    if (cloth->newton_its > 1) PetscCall(PetscSNPrintf(newton, sizeof(newton), "Newton iterations on backward Euler, at most %" PetscInt_FMT ", rtol %g", cloth->newton_its, (double)cloth->newton_rtol));
    PetscCall(PetscViewerASCIIPrintf(viewer, "implicit step: %s; failed solves: %s; contact: %s\n", newton, cloth->ksp_fallback ? "taken on by CG" : "stand", !colliders ? "no collider" : cloth->contact_solve ? "in the solve" : "projected after the step"));
    PetscCall(KSPView(cloth->ksp, viewer));
  }
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothDestroy(Cloth *cloth)
{
  Cloth c;

  PetscFunctionBegin;
  if (!*cloth) PetscFunctionReturn(0);
  c = *cloth;
  PetscValidHeaderSpecific(c, CLOTH_CLASSID, 1);
  if (--((PetscObject)c)->refct > 0) {
    *cloth = NULL;
    PetscFunctionReturn(0);
  }
  if (c->out) PetscCall(ClothOutputClose(c, PETSC_FALSE));
  PetscCall(ClothMeshDestroy(&c->mesh));
  PetscCall(PetscFree(c->lfaces));
  PetscCall(PetscFree(c->ghosts));
  PetscCall(PetscFree3(c->input_of_global, c->mass, c->pinned));
  PetscCall(PetscFree5(c->springs.ends, c->springs.family, c->springs.rest, c->springs.implicit, c->springs.region));
  PetscCall(PetscFree4(c->kappa, c->row, c->implicit_prev, c->implicit_particle));
  PetscCall(PetscFree(c->crossing));
  PetscCall(PetscFree(c->aij_pos));
  PetscCall(ClothSubregionSolveDestroy(c));
  PetscCall(PetscFree(c->blk_ptr));
  PetscCall(PetscFree3(c->blk_col, c->slot, c->blk_val));
  PetscCall(PetscFree(c->pin_indices));
  PetscCall(VecDestroy(&c->X));
  PetscCall(VecDestroy(&c->V));
  PetscCall(VecDestroy(&c->F));
  PetscCall(VecDestroy(&c->Xs));
  PetscCall(VecDestroy(&c->Vs));
  PetscCall(VecDestroy(&c->Kx));
  PetscCall(VecDestroy(&c->Kv));
  PetscCall(VecDestroy(&c->newton_fi0));
  PetscCall(VecDestroy(&c->newton_fk));
  PetscCall(VecDestroy(&c->newton_prev));
  PetscCall(KSPDestroy(&c->ksp_fallback_ksp));
  PetscCall(ClothContactDestroy(c));
  PetscCall(VecDestroy(&c->label));
  PetscCall(VecDestroy(&c->natural));
  PetscCall(VecScatterDestroy(&c->to_natural));
  PetscCall(MatDestroy(&c->A));
  PetscCall(VecDestroy(&c->b));
  PetscCall(VecDestroy(&c->dv));
  PetscCall(VecDestroy(&c->r));
  PetscCall(KSPDestroy(&c->ksp));
  PetscCall(ClothEffectsDestroy(c));
  PetscCall(PetscHeaderDestroy(cloth));
  PetscFunctionReturn(0);
}
