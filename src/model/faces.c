/* Mesh source: a caller's arrays of vertices and faces (ClothSetFaces), made into the cloth by the
   same pipeline as a mesh file (obj.c): the same checks, springs, masses, display faces and pins.

   The arrays are the same on every rank, as ClothSetParticles' are; each rank copies only its
   block of them into the blocks a file reader fills (obj_file.h), which wait in a container
   composed on the cloth until ClothSetUp makes the mesh. The cloth's -hc_mesh becomes the name
   "ClothSetFaces", so that what applies to a mesh file applies to the arrays too: the options
   ClothSetFromOptions reads only with a mesh (-hc_mesh_merge_tolerance), no named pins, no grid
   options, no grid partitioner. */
#include "obj_file.h"

static PetscErrorCode FacesDestroy(void *ctx)
{
  ObjFile *obj = (ObjFile *)ctx;

  PetscFunctionBegin;
  PetscCall(ObjFileDestroy(obj));
  PetscCall(PetscFree(obj));
  PetscFunctionReturn(0);
}

/* Every coordinate finite, every corner a vertex: checked on every rank alike, before anything is kept */
static PetscErrorCode CheckArrays(MPI_Comm comm, PetscInt nv, const PetscReal X[], PetscInt nf, const PetscInt corners[])
{
  PetscFunctionBegin;
  for (PetscInt p = 0; p < nv; p++)
    for (PetscInt k = 0; k < 3; k++)
      PetscCheck(!PetscIsInfOrNanReal(X[3 * p + k]), comm, PETSC_ERR_ARG_OUTOFRANGE, "%s: vertex %" PetscInt_FMT " has a non-finite coordinate (%g)",
                 OBJ_FACES_KEY, p, (double)X[3 * p + k]);
  for (PetscInt f = 0; f < nf; f++)
    for (PetscInt k = 0; k < 4; k++) {
      const PetscInt c = corners[4 * f + k];

      PetscCheck(c < nv && (c >= 0 || (k == 3 && c == -1)), comm, PETSC_ERR_ARG_OUTOFRANGE,
                 "%s: face %" PetscInt_FMT ": corner %" PetscInt_FMT " is %" PetscInt_FMT ", not a vertex (0 to %" PetscInt_FMT "%s)", OBJ_FACES_KEY, f, k, c,
                 nv - 1, k == 3 ? ", or -1 for a triangle" : "");
    }
  PetscFunctionReturn(0);
}

/*
  ClothSetFaces - the cloth's particles and springs from a mesh of triangles and quads, instead
  of the grid or -hc_mesh: nv vertices X (3 per vertex) and nf faces, corners (4 per face,
  0-based vertex indices, the fourth -1 for a triangle). Collective, with the same arrays on
  every rank; call before ClothSetFromOptions (as ClothSetParticles) and ClothSetUp. The mesh is
  made and checked at ClothSetUp as a mesh file is (docs/meshes.md), and its errors name the face
  or vertex by its index ("ClothSetFaces: face 12: ..."). Particle p is vertex p; masses come from
  -hc_density or -hc_mass, pins from -hc_pin_indices or ClothSetPinned.
*/
PetscErrorCode ClothSetFaces(Cloth cloth, PetscInt nv, const PetscReal X[], PetscInt nf, const PetscInt corners[])
{
  MPI_Comm       comm;
  ObjFile       *obj;
  PetscContainer container;
  PetscBool      set;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  comm = PetscObjectComm((PetscObject)cloth);
  PetscCheck(!cloth->setupcalled, comm, PETSC_ERR_ARG_WRONGSTATE, "%s: set the faces before ClothSetUp", OBJ_FACES_KEY);
  PetscCheck(!cloth->shape.user_mesh, comm, PETSC_ERR_ARG_WRONGSTATE, "%s: the cloth already has particles from ClothSetParticles; give one mesh",
             OBJ_FACES_KEY);
  PetscCheck(!cloth->shape.mesh_file[0] || !strcmp(cloth->shape.mesh_file, OBJ_FACES_KEY), comm, PETSC_ERR_ARG_WRONGSTATE,
             "%s: the cloth already has -hc_mesh %s; give one mesh", OBJ_FACES_KEY, cloth->shape.mesh_file);
  PetscCheck(nv >= 3 && nv < PETSC_MAX_INT / 3, comm, PETSC_ERR_ARG_OUTOFRANGE, "%s: need 3 to %d vertices, not %" PetscInt_FMT, OBJ_FACES_KEY,
             PETSC_MAX_INT / 3 - 1, nv);
  PetscCheck(nf >= 1 && nf < PETSC_MAX_INT / 4, comm, PETSC_ERR_ARG_OUTOFRANGE, "%s: need 1 to %d faces, not %" PetscInt_FMT, OBJ_FACES_KEY,
             PETSC_MAX_INT / 4 - 1, nf);
  PetscValidRealPointer(X, 3);
  PetscValidIntPointer(corners, 5);
  PetscCall(CheckArrays(comm, nv, X, nf, corners));

  PetscCall(PetscNew(&obj));
  obj->path      = OBJ_FACES_KEY;
  obj->source    = OBJ_SOURCE_ARRAYS;
  obj->comm      = comm;
  obj->nv_global = nv;
  obj->nf_global = nf;
  PetscCallMPI(MPI_Comm_size(comm, &obj->size));
  PetscCallMPI(MPI_Comm_rank(comm, &obj->rank));
  PetscCall(ClothMeshBlock(comm, nv, &obj->v0, &obj->nv));
  PetscCall(ClothMeshBlock(comm, nf, &obj->f0, &obj->nf));
  PetscCall(PetscMalloc2(3 * obj->nv, &obj->X, obj->nv, &obj->vline));
  PetscCall(PetscArraycpy(obj->X, X + 3 * obj->v0, 3 * obj->nv));
  for (PetscInt p = 0; p < obj->nv; p++) obj->vline[p] = obj->v0 + p;
  PetscCall(PetscMalloc3(4 * obj->nf, &obj->corner, obj->nf, &obj->fline, obj->nf, &obj->fgroup));
  PetscCall(PetscArraycpy(obj->corner, corners + 4 * obj->f0, 4 * obj->nf));
  for (PetscInt f = 0; f < obj->nf; f++) {
    obj->fline[f]  = obj->f0 + f;
    obj->fgroup[f] = -1;
  }
  PetscCall(PetscContainerCreate(comm, &container));
  PetscCall(PetscContainerSetPointer(container, obj));
  PetscCall(PetscContainerSetUserDestroy(container, FacesDestroy));
  PetscCall(PetscObjectCompose((PetscObject)cloth, OBJ_FACES_KEY, (PetscObject)container)); /* replaces earlier faces */
  PetscCall(PetscContainerDestroy(&container));

  PetscCall(PetscStrncpy(cloth->shape.mesh_file, OBJ_FACES_KEY, sizeof(cloth->shape.mesh_file)));
  /* the named pins are the grid's: none unless asked for (and then refused), as with -hc_mesh */
  PetscCall(PetscOptionsHasName(((PetscObject)cloth)->options, ((PetscObject)cloth)->prefix, "-hc_pins", &set));
  if (!set) PetscCall(PetscStrncpy(cloth->pins.names, "none", sizeof(cloth->pins.names)));
  PetscFunctionReturn(0);
}
