/* Mesh sources of triangles and quads (docs/meshes.md): a Wavefront OBJ file, a Gmsh file (-hc_mesh
   name.msh) or the arrays of ClothSetFaces, all made into a mesh by one pipeline.

   Each rank gets its block of the vertices and faces, as the grid builds only its block (an OBJ
   file: every rank reads a chunk, obj_read.c; a Gmsh file: rank 0 streams it to the blocks,
   gmsh_read.c and gmsh.c; the arrays: each rank copies its block, faces.c); then obj_checks.c and
   obj_springs.c work on the blocks (obj_file.h says how): no rank holds the whole file.
   Particle p is the source's vertex p (an OBJ file's vertex p + 1, a Gmsh file's p-th node);
   pins come from -hc_pin_indices.
   Springs, each pair of particles at most once (structural before shear before bending):
     structural: every edge of a face;
     shear: both diagonals of every quad;
     bending: across every edge shared by two faces A and B, for each end w of the edge, w's other
       neighbour in A (its neighbour along A's boundary that is not the edge's other end) joined
       to w's other neighbour in B. Across two triangles that is the one spring between the
       corners opposite the edge; across two quads of a grid, the grid's skip-one springs.
   Mass: each face gives each of its corners an equal share of its area (or -hc_mass each).
   Display faces: the quads of an all-quad mesh, else triangles (quads split along corners 0-2).
   A bad file stops with a message that names the file and the line (ClothSetFaces: the face),
   numbering vertices as the source does (obj_where.c). */
#include "obj_file.h"
#include "parallel/parallel.h"
#include <ctype.h>

/* Everything a source holds (the group names only until the mesh takes them) */
PetscErrorCode ObjFileDestroy(ObjFile *obj)
{
  PetscFunctionBegin;
  PetscCall(PetscFree2(obj->X, obj->vline));
  PetscCall(PetscFree3(obj->corner, obj->fline, obj->fgroup));
  PetscCall(PetscFree(obj->vtag));
  PetscCall(PetscFree2(obj->ftag, obj->ctag));
  PetscCall(PetscFree(obj->cornerX));
  for (PetscInt g = 0; g < obj->ngroups; g++) PetscCall(PetscFree(obj->groups[g]));
  PetscCall(PetscFree(obj->groups));
  PetscFunctionReturn(0);
}

typedef struct {
  PetscInt  vertex;
  PetscReal share;
} MassShare;

typedef struct {
  PetscInt corner[4], group;
} DisplayFace;

/* Each particle's mass: each face gives each of its corners an equal share of its area. The
   shares go to the vertices' blocks in face order, so each mass is summed in the order a
   whole-file reader sums it, to the last bit. */
static PetscErrorCode Masses(Cloth cloth, ObjFile *obj, ClothMesh *mesh)
{
  MassShare   *send, *got;
  PetscMPIInt *dest;
  PetscInt     m = 0, n;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(4 * obj->nf, &send, 4 * obj->nf, &dest));
  for (PetscInt f = 0; f < obj->nf; f++) {
    const PetscInt  n     = ObjFaceSize(&obj->corner[4 * f]);
    const PetscReal share = ObjFaceArea(n, &obj->cornerX[12 * f]) / n;

    for (PetscInt k = 0; k < n; k++, m++) {
      send[m].vertex = obj->corner[4 * f + k];
      send[m].share  = share;
      dest[m]        = ClothBlockOwner(obj->nv_global, obj->size, send[m].vertex);
    }
  }
  PetscCall(ClothExchange(obj->comm, m, dest, sizeof(MassShare), send, &n, &got));
  PetscCall(PetscFree2(send, dest));
  for (PetscInt p = 0; p < mesh->np; p++) mesh->mass[p] = 0;
  for (PetscInt k = 0; k < n; k++) mesh->mass[got[k].vertex - mesh->p0] += got[k].share;
  PetscCall(PetscFree(got));
  for (PetscInt p = 0; p < mesh->np; p++) mesh->mass[p] = cloth->shape.particle_mass > 0 ? cloth->shape.particle_mass : cloth->shape.density * mesh->mass[p];
  PetscFunctionReturn(0);
}

/* Display faces: one size for the output file, so a mesh with any triangle is all triangles
   (quads split along corners 0-2); this rank's block of them */
static PetscErrorCode DisplayFaces(ObjFile *obj, ClothMesh *mesh)
{
  DisplayFace *send, *got;
  PetscMPIInt *dest;
  PetscInt     nq = 0, counts[2], d0, m = 0, n;

  PetscFunctionBegin;
  for (PetscInt f = 0; f < obj->nf; f++) nq += ObjFaceSize(&obj->corner[4 * f]) == 4;
  counts[0] = nq;
  counts[1] = obj->nf;
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, counts, 2, MPIU_INT, MPI_SUM, obj->comm));
  mesh->face_size     = counts[0] == counts[1] ? 4 : 3;
  mesh->nfaces_global = mesh->face_size == 4 ? counts[1] : counts[1] + counts[0];
  {
    const PetscInt mine = mesh->face_size == 4 ? obj->nf : obj->nf + nq;

    PetscCallMPI(MPI_Scan(&mine, &d0, 1, MPIU_INT, MPI_SUM, obj->comm));
    d0 -= mine;
  }
  PetscCall(PetscMalloc2(2 * obj->nf, &send, 2 * obj->nf, &dest));
  for (PetscInt f = 0; f < obj->nf; f++) {
    const PetscInt *c = &obj->corner[4 * f];

    if (mesh->face_size == 4 || ObjFaceSize(c) == 3) {
      for (PetscInt k = 0; k < 4; k++) send[m].corner[k] = c[k];
      send[m++].group = obj->fgroup[f];
    } else {
      const PetscInt split[2][4] = {
        {c[0], c[1], c[2], -1},
        {c[0], c[2], c[3], -1}
      };

      for (PetscInt t = 0; t < 2; t++) {
        for (PetscInt k = 0; k < 4; k++) send[m].corner[k] = split[t][k];
        send[m++].group = obj->fgroup[f];
      }
    }
  }
  for (PetscInt k = 0; k < m; k++) dest[k] = ClothBlockOwner(mesh->nfaces_global, obj->size, d0 + k);
  PetscCall(ClothExchange(obj->comm, m, dest, sizeof(DisplayFace), send, &n, &got));
  PetscCall(PetscFree2(send, dest));
  PetscCall(ClothMeshBlock(obj->comm, mesh->nfaces_global, &mesh->f0, &mesh->nfaces));
  PetscCheck(n == mesh->nfaces, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Block of %" PetscInt_FMT " faces received %" PetscInt_FMT, mesh->nfaces, n);
  PetscCall(PetscMalloc2(mesh->face_size * n, &mesh->faces, n, &mesh->face_group));
  for (PetscInt k = 0; k < n; k++) {
    for (PetscInt c = 0; c < mesh->face_size; c++) mesh->faces[mesh->face_size * k + c] = got[k].corner[c];
    mesh->face_group[k] = got[k].group;
  }
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}

/* The mesh of the source obj names, this rank's block of it; whatever it stops at, what it
   allocated is in obj or in mesh */
static PetscErrorCode MeshFromSource(Cloth cloth, ObjFile *obj, ClothMesh *mesh)
{
  PetscFunctionBegin;
  if (obj->source == OBJ_SOURCE_OBJ) {
    PetscCall(ObjRead(obj));
    PetscCheck(obj->nv_global || obj->nf_global, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
               "-hc_mesh %s: the mesh file is empty (%" PetscInt_FMT " lines, no vertices and no faces)", obj->path, obj->nlines);
    PetscCheck(obj->nf_global, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
               "-hc_mesh %s: the mesh file has no faces (%" PetscInt_FMT " lines, %" PetscInt_FMT " vertices)", obj->path, obj->nlines, obj->nv_global);
  } else if (obj->source == OBJ_SOURCE_GMSH) PetscCall(GmshRead(obj)); /* it refuses a file without faces itself */
  PetscCall(ObjCheckFaces(obj));
  PetscCall(ObjCheckVertices(obj, cloth->shape.merge_tolerance));
  PetscCall(ObjBuildSprings(obj, mesh));

  mesh->np        = obj->nv;
  mesh->p0        = obj->v0;
  mesh->np_global = obj->nv_global;
  PetscCall(PetscMalloc3(3 * mesh->np, &mesh->X, mesh->np, &mesh->mass, mesh->np, &mesh->pinned));
  for (PetscInt p = 0; p < mesh->np; p++) {
    for (PetscInt k = 0; k < 3; k++) mesh->X[3 * p + k] = obj->X[3 * p + k];
    mesh->pinned[p] = PETSC_FALSE;
  }
  PetscCall(Masses(cloth, obj, mesh));
  PetscCall(DisplayFaces(obj, mesh));
  mesh->ngroups = obj->ngroups;
  mesh->groups  = obj->groups; /* the mesh keeps the names */
  obj->groups   = NULL;
  obj->ngroups  = 0;
  PetscFunctionReturn(0);
}

/* Whether a path names a Gmsh file: its extension is .msh (any case) */
static PetscBool IsGmsh(const char path[])
{
  const size_t n = strlen(path);

  return (PetscBool)(n > 4 && path[n - 4] == '.' && tolower((unsigned char)path[n - 3]) == 'm' && tolower((unsigned char)path[n - 2]) == 's' &&
                     tolower((unsigned char)path[n - 1]) == 'h');
}

/*
  ClothMeshCreateOBJ - the mesh of -hc_mesh (an OBJ file, or a Gmsh file by its .msh extension)
  or of ClothSetFaces' arrays, which name themselves as path: particles, masses, springs by
  family, display faces; no pins (ClothMeshApplyPins adds -hc_pin_indices). Collective: every
  rank keeps its block of the mesh.
*/
PetscErrorCode ClothMeshCreateOBJ(Cloth cloth, const char path[], ClothMesh *mesh)
{
  MPI_Comm          comm = PetscObjectComm((PetscObject)cloth);
  ObjFile           file = {0}, *obj = &file;
  PetscContainer    faces;
  PetscBool         set;
  PetscErrorCode    ierr;
  const char *const grid[] = {"-hc_nx", "-hc_ny", "-hc_width", "-hc_height", "-hc_orientation", "-hc_origin"};

  PetscFunctionBegin;
  PetscCall(PetscObjectQuery((PetscObject)cloth, OBJ_FACES_KEY, (PetscObject *)&faces));
  PetscCheck(!faces || !strcmp(path, OBJ_FACES_KEY), comm, PETSC_ERR_ARG_WRONGSTATE,
             "-hc_mesh %s: the cloth already has faces from ClothSetFaces; give one mesh", path);
  PetscCheck(!cloth->shape.user_mesh, comm, PETSC_ERR_ARG_WRONGSTATE, "%s%s: the cloth already has particles from ClothSetParticles; give one mesh",
             faces ? "" : "-hc_mesh ", path);
  /* given, but the mesh sets what they would: say so rather than ignore them silently */
  for (size_t k = 0; k < PETSC_STATIC_ARRAY_LENGTH(grid); k++) {
    PetscCall(PetscOptionsHasName(((PetscObject)cloth)->options, ((PetscObject)cloth)->prefix, grid[k], &set));
    if (set && faces) PetscCall(PetscPrintf(comm, "WARNING: %s does not apply with ClothSetFaces: its arrays give the particles\n", grid[k]));
    else if (set) PetscCall(PetscPrintf(comm, "WARNING: %s does not apply with -hc_mesh %s: the mesh file gives the particles\n", grid[k], path));
  }
  if (faces) PetscCall(PetscContainerGetPointer(faces, (void **)&obj)); /* the blocks ClothSetFaces filled */
  else {
    if (path == cloth->shape.mesh_file) PetscCall(ClothMeshFindFile(cloth, cloth->shape.mesh_file, sizeof(cloth->shape.mesh_file))); /* next to the scene */
    obj->path   = path;
    obj->source = IsGmsh(path) ? OBJ_SOURCE_GMSH : OBJ_SOURCE_OBJ;
    obj->comm   = comm;
    PetscCallMPI(MPI_Comm_size(comm, &obj->size));
    PetscCallMPI(MPI_Comm_rank(comm, &obj->rank));
  }
  ierr = MeshFromSource(cloth, obj, mesh);
  /* a rejected source leaves nothing allocated; the arrays' copy goes with the container */
  if (faces) PetscCall(PetscObjectCompose((PetscObject)cloth, OBJ_FACES_KEY, NULL));
  else PetscCall(ObjFileDestroy(obj));
  PetscCall(ierr);
  PetscFunctionReturn(0);
}
