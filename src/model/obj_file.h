/* The mesh sources' own header (obj.c, obj_*.c, gmsh*.c, faces.c): what a rank holds of a mesh while
   it is made, and the errors every rank reports alike.

   Three sources fill the same blocks of vertices and faces (PetscSplitOwnership's, in the
   source's order, model/block.c): an OBJ file, which every rank reads a chunk of (obj_read.c); a
   Gmsh file, which rank 0 streams to the blocks in batches (gmsh_read.c); and ClothSetFaces'
   arrays, of which each rank copies its block (faces.c). From there each check and the springs
   work on blocks and on data sent to the block that owns a vertex, so no rank ever holds the
   whole file or the whole mesh. */
#ifndef CLOTH_OBJ_FILE_H
#define CLOTH_OBJ_FILE_H

#include "model.h"

/* where a message points: the file and the line */
#define AT "-hc_mesh %s, line %" PetscInt_FMT ": "

/* What the mesh comes from: it decides how messages name places (obj_where.c) */
typedef enum {
  OBJ_SOURCE_OBJ,   /* -hc_mesh file.obj: lines, vertices from 1 */
  OBJ_SOURCE_GMSH,  /* -hc_mesh file.msh: lines, elements and nodes by their tags */
  OBJ_SOURCE_ARRAYS /* ClothSetFaces: faces and vertices from 0 */
} ObjSource;

/* The first error a rank met: the one with the smallest key (a line, or an order a check
   defines) is reported on every rank */
typedef struct {
  PetscInt64     key[2];
  PetscErrorCode code;
  char           message[4096];
} ObjError;

typedef struct {
  const char *path; /* the file, or the function that gave the arrays */
  ObjSource   source;
  MPI_Comm    comm;
  PetscMPIInt size, rank;
  PetscInt    nlines; /* the file's, all chunks */
  /* this rank's block of the vertices: v0 .. v0 + nv - 1 of nv_global (0-based) */
  PetscInt    nv, v0, nv_global;
  PetscReal  *X;     /* 3 per vertex */
  PetscInt   *vline; /* the line of each vertex (ClothSetFaces: its index) */
  PetscInt   *vtag;  /* Gmsh: the node tag of each vertex; NULL for the other sources */
  /* this rank's block of the faces, f0 .. f0 + nf - 1 of nf_global, in file order */
  PetscInt    nf, f0, nf_global;
  PetscInt   *corner;  /* 4 per face, 0-based vertex indices; a triangle's fourth is -1 */
  PetscInt   *fline;   /* the line of each face (ClothSetFaces: its index) */
  PetscInt   *ftag;    /* Gmsh: the element tag of each face; NULL for the other sources */
  PetscInt   *ctag;    /* Gmsh: the node tags of each face's corners, 4 per face; NULL for the others */
  PetscInt   *fgroup;  /* the group of each face, -1 for none */
  PetscReal  *cornerX; /* 12 per face: its corners' positions (a triangle's fourth is its first) */
  char      **groups;  /* the names of `g` lines, in order of first appearance in the file */
  PetscInt    ngroups;
  ObjError    error;
} ObjFile;

static inline PetscInt ObjFaceSize(const PetscInt corner[4])
{
  return corner[3] < 0 ? 3 : 4;
}

static inline PetscReal ObjTriangleArea(const PetscReal *a, const PetscReal *b, const PetscReal *c)
{
  const PetscReal u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const PetscReal n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};

  return 0.5 * PetscSqrtReal(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
}

/* A triangle's area; a quad's vector area, half the cross product of its diagonals (its area
   when it is flat); X: the face's corners' positions, 3 each */
static inline PetscReal ObjFaceArea(PetscInt n, const PetscReal X[12])
{
  if (n == 3) return ObjTriangleArea(&X[0], &X[3], &X[6]);
  {
    const PetscReal p[3] = {X[6] - X[0], X[7] - X[1], X[8] - X[2]};
    const PetscReal q[3] = {X[9] - X[3], X[10] - X[4], X[11] - X[5]};
    const PetscReal c[3] = {p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]};

    return 0.5 * PetscSqrtReal(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  }
}

static inline PetscReal ObjDistance(const PetscReal *a, const PetscReal *b)
{
  return PetscSqrtReal(PetscSqr(a[0] - b[0]) + PetscSqr(a[1] - b[1]) + PetscSqr(a[2] - b[2]));
}

/* ClothSetFaces' blocks wait for the set-up in a container composed on the cloth under this name,
   which is also the mesh's name in messages and in -hc_mesh (faces.c) */
#define OBJ_FACES_KEY "ClothSetFaces"
PETSC_INTERN PetscErrorCode ObjFileDestroy(ObjFile *);

/* errors (obj_error.c): record this rank's, then raise the first of all ranks on every rank */
PETSC_INTERN PetscErrorCode ObjFail(ObjFile *, PetscInt64, PetscInt64, PetscErrorCode, const char[], ...) PETSC_ATTRIBUTE_FORMAT(5, 6);
PETSC_INTERN PetscErrorCode ObjRaise(ObjFile *);
#define ObjFailed(obj) ((obj)->error.code != 0)

/* how messages name places and items of the source (obj_where.c) */
PETSC_INTERN PetscErrorCode ObjFaceWhere(const ObjFile *, PetscInt, PetscInt, char[], size_t);
PETSC_INTERN PetscErrorCode ObjVertexWhere(const ObjFile *, PetscInt, char[], size_t);
PETSC_INTERN const char    *ObjVertexNoun(const ObjFile *, PetscBool);
PETSC_INTERN PetscInt       ObjVertexNumber(const ObjFile *, PetscInt, PetscInt);
PETSC_INTERN PetscInt       ObjCornerNumber(const ObjFile *, PetscInt, PetscInt);
PETSC_INTERN const char    *ObjFaceNoun(const ObjFile *, PetscBool);
PETSC_INTERN PetscInt       ObjFaceNumber(const ObjFile *, PetscInt, PetscInt);

/* the phases (obj_read.c or gmsh_read.c and gmsh.c, obj_checks.c, obj_springs.c) */
PETSC_INTERN PetscErrorCode ObjRead(ObjFile *);
PETSC_INTERN PetscErrorCode GmshRead(ObjFile *);
PETSC_INTERN PetscErrorCode ObjCheckFaces(ObjFile *);
PETSC_INTERN PetscErrorCode ObjCheckVertices(ObjFile *, PetscReal);
PETSC_INTERN PetscErrorCode ObjBuildSprings(ObjFile *, ClothMesh *);

#endif
