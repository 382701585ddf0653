/* How a mesh source's messages name places and items, so that one check speaks each source's
   language:
     OBJ file    "-hc_mesh m.obj, line 12: ... vertex 4 ..."             (vertices from 1, as the file)
     Gmsh file   "-hc_mesh m.msh, line 40, element 17: ... node 9 ..."   (elements and nodes by tag)
     arrays      "ClothSetFaces: face 3: ... vertex 8 ..."               (faces and vertices from 0)
   A face is known by its line (the arrays: its index) and, in a Gmsh file, its element tag; a
   vertex by its index and, in a Gmsh file, its node tag. */
#include "obj_file.h"

/* The start of a message about a face */
PetscErrorCode ObjFaceWhere(const ObjFile *obj, PetscInt line, PetscInt tag, char buf[], size_t len)
{
  PetscFunctionBegin;
  switch (obj->source) {
  case OBJ_SOURCE_OBJ: PetscCall(PetscSNPrintf(buf, len, AT, obj->path, line)); break;
  case OBJ_SOURCE_GMSH: PetscCall(PetscSNPrintf(buf, len, "-hc_mesh %s, line %" PetscInt_FMT ", element %" PetscInt_FMT ": ", obj->path, line, tag)); break;
  case OBJ_SOURCE_ARRAYS: PetscCall(PetscSNPrintf(buf, len, "%s: face %" PetscInt_FMT ": ", obj->path, line)); break;
  }
  PetscFunctionReturn(0);
}

/* The start of a message about a vertex (the message names the vertex itself) */
PetscErrorCode ObjVertexWhere(const ObjFile *obj, PetscInt line, char buf[], size_t len)
{
  PetscFunctionBegin;
  if (obj->source == OBJ_SOURCE_ARRAYS) PetscCall(PetscSNPrintf(buf, len, "%s: ", obj->path));
  else PetscCall(PetscSNPrintf(buf, len, AT, obj->path, line));
  PetscFunctionReturn(0);
}

const char *ObjVertexNoun(const ObjFile *obj, PetscBool plural)
{
  if (obj->source == OBJ_SOURCE_GMSH) return plural ? "nodes" : "node";
  return plural ? "vertices" : "vertex";
}

/* The number a message gives vertex `index` (tag: its node tag, Gmsh only) */
PetscInt ObjVertexNumber(const ObjFile *obj, PetscInt index, PetscInt tag)
{
  switch (obj->source) {
  case OBJ_SOURCE_OBJ: return index + 1;
  case OBJ_SOURCE_GMSH: return tag;
  default: return index;
  }
}

/* The number a message gives corner k of this rank's face f */
PetscInt ObjCornerNumber(const ObjFile *obj, PetscInt f, PetscInt k)
{
  return ObjVertexNumber(obj, obj->corner[4 * f + k], obj->ctag ? obj->ctag[4 * f + k] : -1);
}

/* What a list of faces in a message is made of: lines of an OBJ file, elements of a Gmsh file, faces of the arrays */
const char *ObjFaceNoun(const ObjFile *obj, PetscBool plural)
{
  switch (obj->source) {
  case OBJ_SOURCE_OBJ: return plural ? "lines" : "line";
  case OBJ_SOURCE_GMSH: return plural ? "elements" : "element";
  default: return plural ? "faces" : "face";
  }
}

/* A face's number in such a list */
PetscInt ObjFaceNumber(const ObjFile *obj, PetscInt line, PetscInt tag)
{
  return obj->source == OBJ_SOURCE_GMSH ? tag : line;
}
