/* Mesh source: a Gmsh file (-hc_mesh name.msh), made into the blocks every mesh source fills
   (obj_file.h): rank 0 streams the file (gmsh_read.c); here the faces go to their blocks, their
   corners' node tags become vertex indices, and the physical groups become the mesh's groups.

   Particle p is the file's p-th node, in the order $Nodes lists them, whatever the tags. A tag
   lives on rank tag % size: each block sends its vertices' tags there, and each face block asks
   there for its corners', so that the table of tags is spread over the ranks as the mesh is. A
   tag given twice, and a corner whose tag is not a node, stop the reading with a message naming
   the file, the line and the element. */
#include "gmsh_file.h"
#include "parallel/parallel.h"

/* a node's tag at its rank of the table */
typedef struct {
  PetscInt tag, index, line;
} TagEntry;

/* a corner's question to the table, and its answer */
typedef struct {
  PetscInt tag, slot;
  PetscInt rank;
} TagQuery;

typedef struct {
  PetscInt slot, index;
} TagAnswer;

/* by tag; the sort is stable and the entries come in node order, so a repeated tag's first comes first */
static int CompareEntries(const void *x, const void *y, void *ctx)
{
  const TagEntry *a = (const TagEntry *)x, *b = (const TagEntry *)y;

  return a->tag < b->tag ? -1 : a->tag > b->tag;
}

/* The faces from the ranks the stream sent them to, to their blocks in file order */
static PetscErrorCode FacesToBlocks(ObjFile *obj, GmshBlocks *B)
{
  PetscMPIInt *dest;
  GmshFace    *got;
  PetscInt     n;

  PetscFunctionBegin;
  obj->nf_global = B->nf_global;
  PetscCall(ClothMeshBlock(obj->comm, obj->nf_global, &obj->f0, &obj->nf));
  PetscCall(PetscMalloc1(B->nf, &dest));
  for (PetscInt k = 0; k < B->nf; k++) dest[k] = ClothBlockOwner(obj->nf_global, obj->size, B->faces[k].seq);
  PetscCall(ClothExchange(obj->comm, B->nf, dest, sizeof(GmshFace), B->faces, &n, &got));
  PetscCall(PetscFree(dest));
  PetscCall(PetscFree(B->faces));
  B->nf = 0;
  PetscCheck(n == obj->nf, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Block of %" PetscInt_FMT " faces received %" PetscInt_FMT, obj->nf, n);
  PetscCall(PetscMalloc3(4 * n, &obj->corner, n, &obj->fline, n, &obj->fgroup));
  PetscCall(PetscMalloc2(n, &obj->ftag, 4 * n, &obj->ctag));
  for (PetscInt k = 0; k < n; k++) {
    const PetscInt f = got[k].seq - obj->f0;

    for (PetscInt c = 0; c < 4; c++) {
      obj->ctag[4 * f + c]   = got[k].node[c];
      obj->corner[4 * f + c] = -1; /* until the table answers */
    }
    obj->fline[f]  = got[k].line;
    obj->fgroup[f] = got[k].group;
    obj->ftag[f]   = got[k].tag;
  }
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}

/* The corners' node tags as vertex indices, through the table of tags */
static PetscErrorCode Corners(ObjFile *obj)
{
  TagEntry    *send, *entries;
  TagQuery    *ask, *queries;
  TagAnswer   *answers, *got;
  PetscMPIInt *dest;
  PetscInt     nentries, nask = 0, nqueries, ngot, *tags;

  PetscFunctionBegin;
  /* the table: every node's tag at rank tag % size */
  PetscCall(PetscMalloc1(obj->nv, &send));
  PetscCall(PetscMalloc1(PetscMax(obj->nv, 4 * obj->nf), &dest));
  for (PetscInt p = 0; p < obj->nv; p++) {
    send[p] = (TagEntry){obj->vtag[p], obj->v0 + p, obj->vline[p]};
    dest[p] = (PetscMPIInt)(obj->vtag[p] % obj->size);
  }
  PetscCall(ClothExchange(obj->comm, obj->nv, dest, sizeof(TagEntry), send, &nentries, &entries));
  PetscCall(PetscFree(send));
  if (nentries > 1) PetscCall(PetscTimSort(nentries, entries, sizeof(TagEntry), CompareEntries, NULL)); /* PETSc 3.18's crashes on an empty array */
  PetscCall(PetscMalloc1(nentries, &tags));
  for (PetscInt k = 0; k < nentries; k++) {
    tags[k] = entries[k].tag;
    if (k && tags[k] == tags[k - 1])
      PetscCall(ObjFail(obj, entries[k].line, 0, PETSC_ERR_FILE_UNEXPECTED,
                        AT "node tag %" PetscInt_FMT " is given twice in $Nodes (also on line %" PetscInt_FMT ")", obj->path, entries[k].line, tags[k],
                        entries[k - 1].line));
  }

  /* the corners' questions, and the table's answers */
  PetscCall(PetscMalloc1(4 * obj->nf, &ask));
  for (PetscInt f = 0; f < obj->nf; f++)
    for (PetscInt c = 0; c < ObjFaceSize(&obj->ctag[4 * f]); c++, nask++) {
      ask[nask]  = (TagQuery){obj->ctag[4 * f + c], 4 * f + c, obj->rank};
      dest[nask] = (PetscMPIInt)(obj->ctag[4 * f + c] % obj->size);
    }
  PetscCall(ClothExchange(obj->comm, nask, dest, sizeof(TagQuery), ask, &nqueries, &queries));
  PetscCall(PetscFree(ask));
  PetscCall(PetscMalloc1(nqueries, &answers));
  PetscCall(PetscRealloc(PetscMax(nqueries, 1) * sizeof(PetscMPIInt), &dest));
  for (PetscInt q = 0; q < nqueries; q++) {
    PetscInt at;

    PetscCall(PetscFindInt(queries[q].tag, nentries, tags, &at));
    answers[q] = (TagAnswer){queries[q].slot, at >= 0 ? entries[at].index : -1};
    dest[q]    = (PetscMPIInt)queries[q].rank;
  }
  PetscCall(ClothExchange(obj->comm, nqueries, dest, sizeof(TagAnswer), answers, &ngot, &got));
  PetscCall(PetscFree(answers));
  PetscCall(PetscFree(queries));
  PetscCall(PetscFree(tags));
  PetscCall(PetscFree(entries));
  PetscCall(PetscFree(dest));
  for (PetscInt k = 0; k < ngot; k++) obj->corner[got[k].slot] = got[k].index;
  PetscCall(PetscFree(got));
  for (PetscInt f = 0; f < obj->nf; f++)
    for (PetscInt c = 0; c < ObjFaceSize(&obj->ctag[4 * f]); c++)
      if (obj->corner[4 * f + c] < 0) {
        char where[PETSC_MAX_PATH_LEN + 64];

        PetscCall(ObjFaceWhere(obj, obj->fline[f], obj->ftag[f], where, sizeof(where)));
        PetscCall(
          ObjFail(obj, obj->fline[f], c, PETSC_ERR_FILE_UNEXPECTED, "%snode %" PetscInt_FMT " is not in the file's $Nodes", where, obj->ctag[4 * f + c]));
      }
  PetscCall(ObjRaise(obj));
  PetscFunctionReturn(0);
}

/* The stream, then the blocks; whatever it stops at, what it allocated is in obj or B */
static PetscErrorCode Read(ObjFile *obj, GmshBlocks *B)
{
  PetscFunctionBegin;
  PetscCall(GmshStream(obj, B));
  PetscCall(ObjRaise(obj));
  obj->nlines = B->nlines;
  PetscCheck(B->nf_global, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
             "-hc_mesh %s: no triangles or quadrangles among the file's %" PetscInt_FMT " elements (%" PetscInt_FMT " nodes)", obj->path, B->nelements,
             B->nv_global);
  /* the nodes are in their blocks already */
  obj->nv_global = B->nv_global;
  obj->v0        = B->v0;
  obj->nv        = B->nv;
  obj->X         = B->X;
  obj->vline     = B->vline;
  obj->vtag      = B->vtag;
  B->X           = NULL;
  B->vline = B->vtag = NULL;
  PetscCheck(B->nv_got == obj->nv, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Block of %" PetscInt_FMT " nodes received %" PetscInt_FMT, obj->nv, B->nv_got);
  obj->ngroups = B->ngroups; /* the physical groups, named */
  obj->groups  = B->groups;
  B->ngroups   = 0;
  B->groups    = NULL;
  PetscCall(FacesToBlocks(obj, B));
  PetscCall(Corners(obj));
  PetscFunctionReturn(0);
}

/* Collective: the Gmsh file's nodes and faces in blocks, corners as vertex indices, and its groups */
PetscErrorCode GmshRead(ObjFile *obj)
{
  GmshBlocks     B = {0};
  PetscErrorCode ierr;

  PetscFunctionBegin;
  ierr = Read(obj, &B);
  PetscCall(GmshBlocksDestroy(&B));
  PetscCall(ierr);
  PetscFunctionReturn(0);
}
