/* The Gmsh reader's own header (gmsh_tokens.c, gmsh_read.c, gmsh.c).

   Rank 0 reads the file (ASCII, format 2.2 or 4.1) as a stream of words and sends its nodes and
   surface elements in batches as it goes: a node to the block of its index (the file's order of
   nodes, whose count the file declares first), a triangle or quad to a rank chosen by its order
   among the declared elements (its block comes once their number is known, gmsh.c). So rank 0
   holds one batch, the file's entities and its physical groups, never the mesh. Corners arrive
   as node tags; gmsh.c turns them into vertex indices through a table of tags spread over the
   ranks. */
#ifndef CLOTH_GMSH_FILE_H
#define CLOTH_GMSH_FILE_H

#include "obj_file.h"

/* A word at a time from the file, with the line it is on */
typedef struct {
  FILE     *fp;
  char      buf[1 << 16];
  size_t    n, at;
  long long offset;  /* of buf[0] in the file */
  PetscInt  line;    /* of the next character */
  PetscInt  tokline; /* of the last word */
  PetscBool toolong; /* the last word did not fit in tok */
  char      tok[256];
} GmshTokens;

PETSC_INTERN PetscErrorCode GmshTokensOpen(GmshTokens *, const char[], long long, PetscInt, PetscBool *);
PETSC_INTERN PetscBool      GmshTokensNext(GmshTokens *);
PETSC_INTERN void           GmshTokensRestOfLine(GmshTokens *, char[], size_t);
PETSC_INTERN long long      GmshTokensOffset(const GmshTokens *);
PETSC_INTERN void           GmshTokensClose(GmshTokens *);

/* A node as it goes to its block */
typedef struct {
  PetscReal x[3];
  PetscInt  index, tag, line;
} GmshNode;

/* A triangle or quad: its order among the file's surface elements, its tag, line and group, and
   its corners' node tags (the fourth -1 for a triangle) */
typedef struct {
  PetscInt seq, tag, line, group, node[4];
} GmshFace;

/* What a rank got of the stream: its block of the nodes, and the faces sent to it */
typedef struct {
  PetscInt   nv_global, v0, nv, nv_got;
  PetscReal *X;
  PetscInt  *vline, *vtag;
  GmshFace  *faces;
  PetscInt   nf, maxf;
  /* what rank 0 read, told to every rank at the end */
  PetscInt   nf_global, nelements, nlines, ngroups;
  char     **groups; /* the physical groups' names, in order of first appearance among the faces */
} GmshBlocks;

PETSC_INTERN PetscErrorCode GmshStream(ObjFile *, GmshBlocks *);
PETSC_INTERN PetscErrorCode GmshBlocksDestroy(GmshBlocks *);

#endif
