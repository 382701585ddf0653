/* Reading a Gmsh file (ASCII, format 2.2 or 4.1) on rank 0 and streaming its nodes and surface
   elements to the ranks in rounds (gmsh_file.h says where each goes). Every rank takes part in
   every round: rank 0 says what the round carries, and the items go by ClothExchange. Read are
   $MeshFormat, $PhysicalNames (the names of 2-dimensional groups), $Entities (4.1: each
   surface's first physical group), $Nodes and $Elements; any other section is skipped, as Gmsh
   itself does. Elements: 3-node triangles and 4-node quadrangles are the faces; points and lines
   (of any order) are ignored; anything else is refused, naming the element. The first bad word
   stops the reading with a message that names the file, the line, and the item it was in. */
#include "gmsh_file.h"
#include "parallel/parallel.h"
#include <errno.h>
#include <stdarg.h>

#define BATCH 8192 /* items rank 0 holds before it sends them */

enum {
  ROUND_DONE,
  ROUND_NODES,
  ROUND_FACES
};

typedef struct {
  PetscInt tag, phys; /* a 4.1 surface and its first physical group (0: none) */
} Surface;

typedef struct {
  PetscInt tag;
  char     name[256];
} PhysicalName;

/* Rank 0's reader */
typedef struct {
  ObjFile      *obj;
  GmshBlocks   *B;
  GmshTokens    t;
  PetscInt      version;        /* 22 or 41 */
  const char   *section, *item; /* where the reader is, for messages: "$Nodes", "node" */
  PetscInt      index, count;   /* the item's number (from 1) and how many the section declares */
  GmshNode     *nodes;          /* the batches */
  GmshFace     *faces;
  PetscInt      nn, nfb;
  PetscInt      nodes_declared, nodes_read, elements_declared, elements_read, faces_read;
  PetscBool     seen_nodes, seen_elements, seen_entities;
  Surface      *surfaces;
  PetscInt      nsurfaces, maxsurfaces;
  PetscInt     *groups; /* physical tags in order of first appearance among the faces */
  PetscInt      ngroups, maxgroups;
  PhysicalName *names; /* those of dimension 2 */
  PetscInt      nnames, maxnames;
} Reader;

/* Record the reader's error at line: "-hc_mesh m.msh, line 12: in $Nodes, node 5 of 100: ..." */
static PetscErrorCode Fail(Reader *R, PetscInt line, const char format[], ...)
{
  char    where[128] = "", what[1024];
  size_t  used;
  va_list args;

  PetscFunctionBegin;
  if (R->section && R->item)
    PetscCall(PetscSNPrintf(where, sizeof(where), "in %s, %s %" PetscInt_FMT " of %" PetscInt_FMT ": ", R->section, R->item, R->index, R->count));
  else if (R->section) PetscCall(PetscSNPrintf(where, sizeof(where), "in %s: ", R->section));
  va_start(args, format);
  PetscCall(PetscVSNPrintf(what, sizeof(what), format, &used, args));
  va_end(args);
  PetscCall(ObjFail(R->obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "%s%s", R->obj->path, line, where, what));
  PetscFunctionReturn(0);
}

/* The next word of T, where `what` should be; the end of the file is an error */
static PetscErrorCode Word(Reader *R, GmshTokens *T, const char what[])
{
  PetscFunctionBegin;
  if (!GmshTokensNext(T)) PetscCall(Fail(R, T->tokline, "the file ends where %s should be (is it cut short?)", what));
  else if (T->toolong) PetscCall(Fail(R, T->tokline, "a word of more than %d characters where %s should be", (int)sizeof(T->tok) - 1, what));
  PetscFunctionReturn(0);
}

/* An integer in [lo, hi] */
static PetscErrorCode Integer(Reader *R, GmshTokens *T, const char what[], PetscInt64 lo, PetscInt64 hi, PetscInt *value)
{
  char     *end;
  long long v;

  PetscFunctionBegin;
  *value = 0;
  PetscCall(Word(R, T, what));
  if (ObjFailed(R->obj)) PetscFunctionReturn(0);
  errno = 0;
  v     = strtoll(T->tok, &end, 10);
  if (end == T->tok || *end || errno == ERANGE) PetscCall(Fail(R, T->tokline, "'%s' is not %s (an integer)", T->tok, what));
  else if (v < lo || v > hi) PetscCall(Fail(R, T->tokline, "'%s' is out of range for %s (%lld to %lld)", T->tok, what, (long long)lo, (long long)hi));
  else *value = (PetscInt)v;
  PetscFunctionReturn(0);
}

/* A finite real number */
static PetscErrorCode Real(Reader *R, const char what[], PetscReal *value)
{
  char *end;

  PetscFunctionBegin;
  PetscCall(Word(R, &R->t, what));
  if (ObjFailed(R->obj)) PetscFunctionReturn(0);
  *value = strtod(R->t.tok, &end);
  if (end == R->t.tok || *end) PetscCall(Fail(R, R->t.tokline, "'%s' is not %s (a number)", R->t.tok, what));
  else if (PetscIsInfOrNanReal(*value)) PetscCall(Fail(R, R->t.tokline, "%s '%s' is not finite", what, R->t.tok));
  PetscFunctionReturn(0);
}

/* k words, whatever they are */
static PetscErrorCode Skip(Reader *R, PetscInt k, const char what[])
{
  PetscFunctionBegin;
  for (PetscInt i = 0; i < k && !ObjFailed(R->obj); i++) PetscCall(Word(R, &R->t, what));
  PetscFunctionReturn(0);
}

/* The word that closes the section */
static PetscErrorCode End(Reader *R, const char end[])
{
  PetscFunctionBegin;
  R->item = NULL;
  PetscCall(Word(R, &R->t, end));
  if (!ObjFailed(R->obj) && strcmp(R->t.tok, end))
    PetscCall(Fail(R, R->t.tokline, "'%s' where %s should close the section (does it hold more than it declares?)", R->t.tok, end));
  PetscFunctionReturn(0);
}

/* One round, collective: rank 0 says what it sends (what[0]: the kind, what[1]: the count its
   destinations depend on), the items go to their ranks, and each rank keeps what it got */
static PetscErrorCode Round(ObjFile *obj, GmshBlocks *B, PetscInt what[2], PetscInt n, const void *items)
{
  PetscMPIInt *dest;
  PetscInt     m;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Bcast(what, 2, MPIU_INT, 0, obj->comm));
  if (what[0] == ROUND_DONE) PetscFunctionReturn(0);
  PetscCall(PetscMalloc1(n, &dest));
  if (what[0] == ROUND_NODES) {
    const GmshNode *send = (const GmshNode *)items;
    GmshNode       *got;

    if (!B->X) {
      B->nv_global = what[1];
      PetscCall(ClothMeshBlock(obj->comm, B->nv_global, &B->v0, &B->nv));
      PetscCall(PetscMalloc2(3 * B->nv, &B->X, B->nv, &B->vline));
      PetscCall(PetscMalloc1(B->nv, &B->vtag));
    }
    for (PetscInt k = 0; k < n; k++) dest[k] = ClothBlockOwner(B->nv_global, obj->size, send[k].index);
    PetscCall(ClothExchange(obj->comm, n, dest, sizeof(GmshNode), items, &m, &got));
    for (PetscInt k = 0; k < m; k++) {
      const PetscInt i = got[k].index - B->v0;

      for (PetscInt d = 0; d < 3; d++) B->X[3 * i + d] = got[k].x[d];
      B->vline[i] = got[k].line;
      B->vtag[i]  = got[k].tag;
    }
    B->nv_got += m;
    PetscCall(PetscFree(got));
  } else {
    const GmshFace *send = (const GmshFace *)items;
    GmshFace       *got;

    for (PetscInt k = 0; k < n; k++) dest[k] = ClothBlockOwner(what[1], obj->size, send[k].seq);
    PetscCall(ClothExchange(obj->comm, n, dest, sizeof(GmshFace), items, &m, &got));
    if (B->nf + m > B->maxf) {
      B->maxf = PetscMax(2 * B->maxf, B->nf + m);
      PetscCall(PetscRealloc(B->maxf * sizeof(GmshFace), &B->faces));
    }
    PetscCall(PetscArraycpy(B->faces + B->nf, got, m));
    B->nf += m;
    PetscCall(PetscFree(got));
  }
  PetscCall(PetscFree(dest));
  PetscFunctionReturn(0);
}

static PetscErrorCode FlushNodes(Reader *R)
{
  PetscInt what[2] = {ROUND_NODES, R->nodes_declared};

  PetscFunctionBegin;
  PetscCall(Round(R->obj, R->B, what, R->nn, R->nodes));
  R->nn = 0;
  PetscFunctionReturn(0);
}

static PetscErrorCode FlushFaces(Reader *R)
{
  PetscInt what[2] = {ROUND_FACES, R->elements_declared};

  PetscFunctionBegin;
  PetscCall(Round(R->obj, R->B, what, R->nfb, R->faces));
  R->nfb = 0;
  PetscFunctionReturn(0);
}

static PetscErrorCode AddNode(Reader *R, PetscInt tag, PetscInt line, const PetscReal x[3])
{
  GmshNode *n = &R->nodes[R->nn++];

  PetscFunctionBegin;
  for (PetscInt d = 0; d < 3; d++) n->x[d] = x[d];
  n->index = R->nodes_read++;
  n->tag   = tag;
  n->line  = line;
  if (R->nn == BATCH) PetscCall(FlushNodes(R));
  PetscFunctionReturn(0);
}

/* The group of a face of physical group phys (0: none): its number in order of first appearance */
static PetscErrorCode GroupOf(Reader *R, PetscInt phys, PetscInt *group)
{
  PetscFunctionBegin;
  *group = -1;
  if (phys <= 0) PetscFunctionReturn(0);
  for (*group = 0; *group < R->ngroups; (*group)++)
    if (R->groups[*group] == phys) PetscFunctionReturn(0);
  if (R->ngroups == R->maxgroups) {
    R->maxgroups = PetscMax(8, 2 * R->maxgroups);
    PetscCall(PetscRealloc(R->maxgroups * sizeof(PetscInt), &R->groups));
  }
  R->groups[R->ngroups++] = phys;
  PetscFunctionReturn(0);
}

/* An element's node tags (n of them) and, for a triangle or quad, the face */
static PetscErrorCode ElementNodes(Reader *R, PetscInt tag, PetscInt line, PetscInt n, PetscBool face, PetscInt phys)
{
  GmshFace *f = &R->faces[R->nfb];

  PetscFunctionBegin;
  f->node[3] = -1;
  for (PetscInt k = 0; k < n && !ObjFailed(R->obj); k++) {
    PetscInt v;

    PetscCall(Integer(R, &R->t, "a node tag", 1, PETSC_MAX_INT, &v));
    if (face) f->node[k] = v;
  }
  if (ObjFailed(R->obj) || !face) PetscFunctionReturn(0);
  f->seq  = R->faces_read++;
  f->tag  = tag;
  f->line = line;
  PetscCall(GroupOf(R, phys, &f->group));
  if (++R->nfb == BATCH) PetscCall(FlushFaces(R));
  PetscFunctionReturn(0);
}

/* The nodes of an element type that is a face (3 or 4), ignored (a point or line: its node count
   as a negative number), or refused (0) */
static PetscInt TypeNodes(PetscInt type)
{
  switch (type) {
  case 2: return 3;
  case 3: return 4;
  case 15: return -1; /* point */
  case 1: return -2;  /* lines: 2, 3, 4, 5 and 6 nodes */
  case 8: return -3;
  case 26: return -4;
  case 27: return -5;
  case 28: return -6;
  default: return 0;
  }
}

/* An element of a type no cloth is made of: say what it is and what to do */
static PetscErrorCode Refuse(Reader *R, PetscInt tag, PetscInt line, PetscInt type)
{
  const char *what = "an element of a type this reader does not know", *hint = "";

  PetscFunctionBegin;
  switch (type) {
  case 9: what = "a 6-node second-order triangle"; break;
  case 10: what = "a 9-node second-order quadrangle"; break;
  case 16: what = "an 8-node second-order quadrangle"; break;
  case 4: what = "a 4-node tetrahedron"; break;
  case 5: what = "an 8-node hexahedron"; break;
  case 6: what = "a 6-node prism"; break;
  case 7: what = "a 5-node pyramid"; break;
  default:
    if (type >= 20 && type <= 25) what = "a high-order triangle";
    else if (type == 11 || (type >= 29 && type <= 31)) what = "a high-order tetrahedron";
    else if (type >= 12 && type <= 14) what = "a second-order volume element";
    else if (type >= 17 && type <= 19) what = "a second-order volume element";
  }
  if (type == 9 || type == 10 || type == 16 || (type >= 20 && type <= 25)) hint = "; mesh with first-order elements (Gmsh's Mesh.ElementOrder 1)";
  else if (type >= 4 && type != 15) hint = "; a cloth is a surface: save the surface mesh only";
  PetscCall(Fail(R, line,
                 "element %" PetscInt_FMT " is %s (Gmsh type %" PetscInt_FMT
                 "): only 3-node triangles and 4-node quadrangles make a cloth (points and lines are ignored)%s",
                 tag, what, type, hint));
  PetscFunctionReturn(0);
}

/* "$MeshFormat\n2.2 0 8\n$EndMeshFormat" or 4.1 */
static PetscErrorCode MeshFormat(Reader *R)
{
  PetscInt type, size;

  PetscFunctionBegin;
  R->section = "$MeshFormat";
  PetscCall(Word(R, &R->t, "the format version"));
  if (ObjFailed(R->obj)) PetscFunctionReturn(0);
  if (!strcmp(R->t.tok, "2.2")) R->version = 22;
  else if (!strcmp(R->t.tok, "4.1")) R->version = 41;
  else {
    PetscCall(Fail(R, R->t.tokline, "format version %s is not read: save the mesh in format 4.1 or 2.2 (gmsh -format msh41, or msh22)", R->t.tok));
    PetscFunctionReturn(0);
  }
  PetscCall(Integer(R, &R->t, "the file type (0: ASCII)", 0, 1, &type));
  if (!ObjFailed(R->obj) && type == 1) PetscCall(Fail(R, R->t.tokline, "a binary file: only ASCII files are read (save with Gmsh's Mesh.Binary 0)"));
  if (!ObjFailed(R->obj)) PetscCall(Integer(R, &R->t, "the data size", 1, 16, &size));
  if (!ObjFailed(R->obj)) PetscCall(End(R, "$EndMeshFormat"));
  PetscFunctionReturn(0);
}

/* The names of the 2-dimensional physical groups: `dim tag "name"` */
static PetscErrorCode PhysicalNames(Reader *R)
{
  PetscInt n;

  PetscFunctionBegin;
  R->section = "$PhysicalNames";
  PetscCall(Integer(R, &R->t, "the number of names", 0, PETSC_MAX_INT, &n));
  R->item  = "name";
  R->count = n;
  for (R->index = 1; R->index <= n && !ObjFailed(R->obj); R->index++) {
    PetscInt dim, tag;
    char     name[256];

    PetscCall(Integer(R, &R->t, "a dimension", 0, 3, &dim));
    if (!ObjFailed(R->obj)) PetscCall(Integer(R, &R->t, "a physical tag", PETSC_MIN_INT, PETSC_MAX_INT, &tag));
    if (ObjFailed(R->obj)) break;
    GmshTokensRestOfLine(&R->t, name, sizeof(name));
    if (dim != 2) continue;
    if (R->nnames == R->maxnames) {
      R->maxnames = PetscMax(8, 2 * R->maxnames);
      PetscCall(PetscRealloc(R->maxnames * sizeof(PhysicalName), &R->names));
    }
    R->names[R->nnames].tag = tag;
    {
      const size_t len = strlen(name);
      const char  *s   = name;
      size_t       l   = len;

      if (l >= 2 && name[0] == '"' && name[l - 1] == '"') {
        s++;
        l -= 2;
      }
      PetscCall(PetscSNPrintf(R->names[R->nnames].name, sizeof(R->names[R->nnames].name), "%.*s", (int)l, s));
    }
    R->nnames++;
  }
  if (!ObjFailed(R->obj)) PetscCall(End(R, "$EndPhysicalNames"));
  PetscFunctionReturn(0);
}

/* 4.1's entities: each surface's first physical group, the groups of its faces */
static PetscErrorCode Entities(Reader *R)
{
  PetscInt    count[4];
  const char *items[4] = {"point", "curve", "surface", "volume"};

  PetscFunctionBegin;
  R->section       = "$Entities";
  R->seen_entities = PETSC_TRUE;
  for (PetscInt d = 0; d < 4 && !ObjFailed(R->obj); d++) PetscCall(Integer(R, &R->t, "a number of entities", 0, PETSC_MAX_INT, &count[d]));
  for (PetscInt d = 0; d < 4 && !ObjFailed(R->obj); d++) {
    R->item  = items[d];
    R->count = count[d];
    for (R->index = 1; R->index <= count[d] && !ObjFailed(R->obj); R->index++) {
      PetscInt tag, nphys, phys = 0, nbound;

      PetscCall(Integer(R, &R->t, "an entity tag", PETSC_MIN_INT, PETSC_MAX_INT, &tag));
      PetscCall(Skip(R, d ? 6 : 3, "a coordinate of the entity's box"));
      if (!ObjFailed(R->obj)) PetscCall(Integer(R, &R->t, "a number of physical tags", 0, PETSC_MAX_INT, &nphys));
      for (PetscInt k = 0; k < nphys && !ObjFailed(R->obj); k++) {
        PetscInt p;

        PetscCall(Integer(R, &R->t, "a physical tag", PETSC_MIN_INT, PETSC_MAX_INT, &p));
        if (!k) phys = p;
      }
      if (d && !ObjFailed(R->obj)) {
        PetscCall(Integer(R, &R->t, "a number of bounding entities", 0, PETSC_MAX_INT, &nbound));
        PetscCall(Skip(R, nbound, "a bounding entity's tag"));
      }
      if (d != 2 || ObjFailed(R->obj)) continue;
      if (R->nsurfaces == R->maxsurfaces) {
        R->maxsurfaces = PetscMax(16, 2 * R->maxsurfaces);
        PetscCall(PetscRealloc(R->maxsurfaces * sizeof(Surface), &R->surfaces));
      }
      R->surfaces[R->nsurfaces].tag    = tag;
      R->surfaces[R->nsurfaces++].phys = phys;
    }
  }
  if (!ObjFailed(R->obj)) PetscCall(End(R, "$EndEntities"));
  PetscFunctionReturn(0);
}

/* 2.2: `n`, then n lines `tag x y z` */
static PetscErrorCode Nodes22(Reader *R)
{
  PetscFunctionBegin;
  PetscCall(Integer(R, &R->t, "the number of nodes", 0, PETSC_MAX_INT / 3, &R->nodes_declared));
  R->item  = "node";
  R->count = R->nodes_declared;
  for (R->index = 1; R->index <= R->nodes_declared && !ObjFailed(R->obj); R->index++) {
    PetscInt  tag, line;
    PetscReal x[3];

    PetscCall(Integer(R, &R->t, "a node tag", 1, PETSC_MAX_INT, &tag));
    line = R->t.tokline;
    for (PetscInt d = 0; d < 3 && !ObjFailed(R->obj); d++) PetscCall(Real(R, "a coordinate", &x[d]));
    if (!ObjFailed(R->obj)) PetscCall(AddNode(R, tag, line, x));
  }
  PetscFunctionReturn(0);
}

/* 4.1: `blocks n min max`, then per block `dim entity parametric n`, its n tags, then their n
   coordinate lines (x y z and, when parametric, dim more). A second reader goes through the tags
   while the first reads the coordinates, so that no block is held whole. */
static PetscErrorCode Nodes41(Reader *R)
{
  PetscInt blocks, lo, hi;

  PetscFunctionBegin;
  PetscCall(Integer(R, &R->t, "the number of node blocks", 0, PETSC_MAX_INT, &blocks));
  PetscCall(Integer(R, &R->t, "the number of nodes", 0, PETSC_MAX_INT / 3, &R->nodes_declared));
  PetscCall(Integer(R, &R->t, "the smallest node tag", 0, PETSC_MAX_INT, &lo));
  PetscCall(Integer(R, &R->t, "the largest node tag", 0, PETSC_MAX_INT, &hi));
  for (PetscInt b = 0; b < blocks && !ObjFailed(R->obj); b++) {
    PetscInt   dim, entity, parametric, n, line;
    long long  at;
    GmshTokens tags;
    PetscBool  ok;

    R->item  = "node block";
    R->index = b + 1;
    R->count = blocks;
    PetscCall(Integer(R, &R->t, "the block's dimension", 0, 3, &dim));
    PetscCall(Integer(R, &R->t, "the block's entity tag", PETSC_MIN_INT, PETSC_MAX_INT, &entity));
    PetscCall(Integer(R, &R->t, "whether the block is parametric (0 or 1)", 0, 1, &parametric));
    PetscCall(Integer(R, &R->t, "the block's number of nodes", 0, PETSC_MAX_INT, &n));
    if (ObjFailed(R->obj)) break;
    if (n > R->nodes_declared - R->nodes_read) {
      PetscCall(Fail(R, R->t.tokline, "the blocks hold more nodes than the %" PetscInt_FMT " the section declares", R->nodes_declared));
      break;
    }
    at   = GmshTokensOffset(&R->t);
    line = R->t.line;
    PetscCall(Skip(R, n, "a node tag"));
    if (ObjFailed(R->obj)) break;
    PetscCall(GmshTokensOpen(&tags, R->obj->path, at, line, &ok));
    if (!ok) {
      PetscCall(Fail(R, line, "cannot open the mesh file again for the block's tags: %s", strerror(errno)));
      GmshTokensClose(&tags);
      break;
    }
    R->item  = "node";
    R->count = R->nodes_declared;
    for (PetscInt k = 0; k < n && !ObjFailed(R->obj); k++) {
      PetscInt  tag, xline = 0;
      PetscReal x[3], extra;

      R->index = R->nodes_read + 1;
      PetscCall(Integer(R, &tags, "a node tag", 1, PETSC_MAX_INT, &tag));
      for (PetscInt d = 0; d < 3 && !ObjFailed(R->obj); d++) {
        PetscCall(Real(R, "a coordinate", &x[d]));
        if (!d) xline = R->t.tokline;
      }
      for (PetscInt d = 0; parametric && d < dim && !ObjFailed(R->obj); d++) PetscCall(Real(R, "a parametric coordinate", &extra));
      if (!ObjFailed(R->obj)) PetscCall(AddNode(R, tag, xline, x));
    }
    GmshTokensClose(&tags);
  }
  if (!ObjFailed(R->obj) && R->nodes_read != R->nodes_declared) {
    R->item = NULL;
    PetscCall(Fail(R, R->t.tokline, "the blocks hold %" PetscInt_FMT " nodes, the section declares %" PetscInt_FMT, R->nodes_read, R->nodes_declared));
  }
  PetscFunctionReturn(0);
}

/* 2.2: `n`, then n lines `tag type ntags tags... nodes...`; a face's group is its first tag (physical) */
static PetscErrorCode Elements22(Reader *R)
{
  PetscFunctionBegin;
  PetscCall(Integer(R, &R->t, "the number of elements", 0, PETSC_MAX_INT, &R->elements_declared));
  R->item  = "element";
  R->count = R->elements_declared;
  for (R->index = 1; R->index <= R->elements_declared && !ObjFailed(R->obj); R->index++) {
    PetscInt tag, line, type, ntags, phys = 0, nodes;

    PetscCall(Integer(R, &R->t, "an element tag", 1, PETSC_MAX_INT, &tag));
    line = R->t.tokline;
    PetscCall(Integer(R, &R->t, "an element type", 1, PETSC_MAX_INT, &type));
    PetscCall(Integer(R, &R->t, "a number of tags", 0, PETSC_MAX_INT, &ntags));
    for (PetscInt k = 0; k < ntags && !ObjFailed(R->obj); k++) {
      PetscInt v;

      PetscCall(Integer(R, &R->t, "an element's tag", PETSC_MIN_INT, PETSC_MAX_INT, &v));
      if (!k) phys = v;
    }
    if (ObjFailed(R->obj)) break;
    nodes = TypeNodes(type);
    if (!nodes) PetscCall(Refuse(R, tag, line, type));
    else PetscCall(ElementNodes(R, tag, line, PetscAbsInt(nodes), (PetscBool)(nodes > 0), phys));
    R->elements_read++;
  }
  PetscFunctionReturn(0);
}

/* The physical group of a 4.1 surface (0: none, or no $Entities) */
static PetscInt SurfaceGroup(const Reader *R, PetscInt entity)
{
  for (PetscInt s = 0; s < R->nsurfaces; s++)
    if (R->surfaces[s].tag == entity) return R->surfaces[s].phys;
  return 0;
}

/* 4.1: `blocks n min max`, then per block `dim entity type n` and n lines `tag nodes...`; a
   face's group is its surface's first physical group */
static PetscErrorCode Elements41(Reader *R)
{
  PetscInt blocks, lo, hi;

  PetscFunctionBegin;
  PetscCall(Integer(R, &R->t, "the number of element blocks", 0, PETSC_MAX_INT, &blocks));
  PetscCall(Integer(R, &R->t, "the number of elements", 0, PETSC_MAX_INT, &R->elements_declared));
  PetscCall(Integer(R, &R->t, "the smallest element tag", 0, PETSC_MAX_INT, &lo));
  PetscCall(Integer(R, &R->t, "the largest element tag", 0, PETSC_MAX_INT, &hi));
  for (PetscInt b = 0; b < blocks && !ObjFailed(R->obj); b++) {
    PetscInt dim, entity, type, n, nodes, phys;

    R->item  = "element block";
    R->index = b + 1;
    R->count = blocks;
    PetscCall(Integer(R, &R->t, "the block's dimension", 0, 3, &dim));
    PetscCall(Integer(R, &R->t, "the block's entity tag", PETSC_MIN_INT, PETSC_MAX_INT, &entity));
    PetscCall(Integer(R, &R->t, "the block's element type", 1, PETSC_MAX_INT, &type));
    PetscCall(Integer(R, &R->t, "the block's number of elements", 0, PETSC_MAX_INT, &n));
    if (ObjFailed(R->obj)) break;
    if (n > R->elements_declared - R->elements_read) {
      PetscCall(Fail(R, R->t.tokline, "the blocks hold more elements than the %" PetscInt_FMT " the section declares", R->elements_declared));
      break;
    }
    nodes    = TypeNodes(type);
    phys     = SurfaceGroup(R, entity);
    R->item  = "element";
    R->count = R->elements_declared;
    for (PetscInt k = 0; k < n && !ObjFailed(R->obj); k++) {
      PetscInt tag, line;

      R->index = R->elements_read + 1;
      PetscCall(Integer(R, &R->t, "an element tag", 1, PETSC_MAX_INT, &tag));
      line = R->t.tokline;
      if (ObjFailed(R->obj)) break;
      if (!nodes) PetscCall(Refuse(R, tag, line, type));
      else PetscCall(ElementNodes(R, tag, line, PetscAbsInt(nodes), (PetscBool)(nodes > 0), phys));
      R->elements_read++;
    }
  }
  if (!ObjFailed(R->obj) && R->elements_read != R->elements_declared) {
    R->item = NULL;
    PetscCall(Fail(R, R->t.tokline, "the blocks hold %" PetscInt_FMT " elements, the section declares %" PetscInt_FMT, R->elements_read, R->elements_declared));
  }
  PetscFunctionReturn(0);
}

/* A section this reader has no use for: everything up to its $End word */
static PetscErrorCode SkipSection(Reader *R, const char name[])
{
  char end[sizeof(R->t.tok) + 8];

  PetscFunctionBegin;
  PetscCall(PetscSNPrintf(end, sizeof(end), "$End%s", name + 1));
  R->section = name;
  do PetscCall(Word(R, &R->t, end));
  while (!ObjFailed(R->obj) && strcmp(R->t.tok, end));
  PetscFunctionReturn(0);
}

/* The file's sections, until the end or the first error */
static PetscErrorCode Sections(Reader *R)
{
  char name[sizeof(R->t.tok)];

  PetscFunctionBegin;
  if (!GmshTokensNext(&R->t) || strcmp(R->t.tok, "$MeshFormat")) {
    PetscCall(Fail(R, R->t.tokline ? R->t.tokline : 1, "not a Gmsh file: it does not start with $MeshFormat"));
    PetscFunctionReturn(0);
  }
  PetscCall(MeshFormat(R));
  while (!ObjFailed(R->obj) && GmshTokensNext(&R->t)) {
    PetscCall(PetscStrncpy(name, R->t.tok, sizeof(name)));
    R->section = NULL;
    R->item    = NULL;
    if (name[0] != '$') PetscCall(Fail(R, R->t.tokline, "'%s' outside any section", name));
    else if (!strcmp(name, "$MeshFormat") || (!strcmp(name, "$Nodes") && R->seen_nodes) || (!strcmp(name, "$Elements") && R->seen_elements) ||
             (!strcmp(name, "$Entities") && R->seen_entities))
      PetscCall(Fail(R, R->t.tokline, "a second %s section", name));
    else if (!strcmp(name, "$PhysicalNames")) PetscCall(PhysicalNames(R));
    else if (!strcmp(name, "$Entities") && R->version == 41) PetscCall(Entities(R));
    else if (!strcmp(name, "$Nodes")) {
      R->section    = "$Nodes";
      R->seen_nodes = PETSC_TRUE;
      PetscCall(R->version == 41 ? Nodes41(R) : Nodes22(R));
      if (!ObjFailed(R->obj)) PetscCall(End(R, "$EndNodes"));
    } else if (!strcmp(name, "$Elements")) {
      R->section       = "$Elements";
      R->seen_elements = PETSC_TRUE;
      PetscCall(R->version == 41 ? Elements41(R) : Elements22(R));
      if (!ObjFailed(R->obj)) PetscCall(End(R, "$EndElements"));
    } else PetscCall(SkipSection(R, name));
  }
  R->section = NULL;
  if (!ObjFailed(R->obj) && !R->seen_nodes) PetscCall(Fail(R, R->t.tokline, "the file has no $Nodes section"));
  if (!ObjFailed(R->obj) && !R->seen_elements) PetscCall(Fail(R, R->t.tokline, "the file has no $Elements section"));
  PetscFunctionReturn(0);
}

/* Rank 0: read the file and send what it holds; then the file's counts and group names */
static PetscErrorCode ReadAndSend(ObjFile *obj, GmshBlocks *B)
{
  Reader    R = {0};
  PetscBool ok;

  PetscFunctionBegin;
  R.obj = obj;
  R.B   = B;
  PetscCall(PetscMalloc2(BATCH, &R.nodes, BATCH, &R.faces));
  PetscCall(GmshTokensOpen(&R.t, obj->path, 0, 1, &ok));
  if (!ok) PetscCall(ObjFail(obj, 0, 0, PETSC_ERR_FILE_OPEN, "-hc_mesh %s: cannot open the mesh file: %s", obj->path, strerror(errno)));
  else PetscCall(Sections(&R));
  GmshTokensClose(&R.t);
  if (R.nn) PetscCall(FlushNodes(&R));
  if (R.nfb) PetscCall(FlushFaces(&R));
  B->nf_global = R.faces_read;
  B->nelements = R.elements_read;
  B->nlines    = R.t.line;
  B->ngroups   = R.ngroups;
  PetscCall(PetscMalloc1(R.ngroups, &B->groups));
  for (PetscInt g = 0; g < R.ngroups; g++) {
    char number[32];

    PetscCall(PetscSNPrintf(number, sizeof(number), "%" PetscInt_FMT, R.groups[g]));
    B->groups[g] = NULL;
    for (PetscInt k = 0; k < R.nnames && !B->groups[g]; k++)
      if (R.names[k].tag == R.groups[g]) PetscCall(PetscStrallocpy(R.names[k].name, &B->groups[g]));
    if (!B->groups[g]) PetscCall(PetscStrallocpy(number, &B->groups[g])); /* an unnamed group is known by its number */
  }
  PetscCall(PetscFree2(R.nodes, R.faces));
  PetscCall(PetscFree(R.surfaces));
  PetscCall(PetscFree(R.groups));
  PetscCall(PetscFree(R.names));
  PetscFunctionReturn(0);
}

/* Rank 0's counts and group names to every rank */
static PetscErrorCode ShareSummary(ObjFile *obj, GmshBlocks *B)
{
  PetscInt info[4] = {B->nf_global, B->nelements, B->nlines, B->ngroups}, len = 0;
  char    *names;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Bcast(info, 4, MPIU_INT, 0, obj->comm));
  if (obj->rank) {
    B->nf_global = info[0];
    B->nelements = info[1];
    B->nlines    = info[2];
    B->ngroups   = info[3];
    PetscCall(PetscCalloc1(B->ngroups, &B->groups));
  }
  for (PetscInt g = 0; !obj->rank && g < B->ngroups; g++) len += (PetscInt)strlen(B->groups[g]) + 1;
  PetscCallMPI(MPI_Bcast(&len, 1, MPIU_INT, 0, obj->comm));
  PetscCall(PetscMalloc1(len + 1, &names));
  for (PetscInt g = 0, at = 0; !obj->rank && g < B->ngroups; at += (PetscInt)strlen(B->groups[g]) + 1, g++) PetscCall(PetscStrcpy(names + at, B->groups[g]));
  PetscCallMPI(MPI_Bcast(names, (PetscMPIInt)len, MPI_CHAR, 0, obj->comm));
  for (PetscInt g = 0, at = 0; obj->rank && g < B->ngroups; at += (PetscInt)strlen(names + at) + 1, g++) PetscCall(PetscStrallocpy(names + at, &B->groups[g]));
  PetscCall(PetscFree(names));
  PetscFunctionReturn(0);
}

/* Collective: the stream of the file from rank 0 into every rank's blocks; a reading error is
   recorded in obj (on rank 0) for the caller to raise */
PetscErrorCode GmshStream(ObjFile *obj, GmshBlocks *B)
{
  PetscInt done[2] = {ROUND_DONE, 0};

  PetscFunctionBegin;
  if (!obj->rank) {
    PetscCall(ReadAndSend(obj, B));
    PetscCall(Round(obj, B, done, 0, NULL));
  } else {
    PetscInt what[2];

    do {
      what[0] = what[1] = 0;
      PetscCall(Round(obj, B, what, 0, NULL));
    } while (what[0] != ROUND_DONE);
  }
  PetscCall(ShareSummary(obj, B));
  PetscFunctionReturn(0);
}

PetscErrorCode GmshBlocksDestroy(GmshBlocks *B)
{
  PetscFunctionBegin;
  PetscCall(PetscFree2(B->X, B->vline));
  PetscCall(PetscFree(B->vtag));
  PetscCall(PetscFree(B->faces));
  for (PetscInt g = 0; g < B->ngroups; g++) PetscCall(PetscFree(B->groups[g]));
  PetscCall(PetscFree(B->groups));
  PetscFunctionReturn(0);
}
