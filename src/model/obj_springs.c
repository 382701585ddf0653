/* The springs of a mesh from its faces (the rules: obj.c), on blocks, whatever its source. Each face's edges go to
   the block of the edge's lower vertex, which finds the one or two faces of every edge there:
   the edge's structural spring, and across two faces the bending ones. Every spring candidate
   then goes to the block of its lower end, which keeps each pair once (its first family) in the
   order (family, lower end, upper end) that numbers the springs, and the springs go to their
   blocks of that numbering. */
#include "obj_file.h"
#include "parallel/parallel.h"

/* the edge from corner k to corner k + 1 of a face, ends sorted; with the face, for the bending
   springs and the messages (the face's line and Gmsh tag, the ends' numbers in the source's words) */
typedef struct {
  PetscInt a, b, face, k, line, tag, na, nb, corner[4];
} FaceEdge;

/* a spring candidate, ends sorted */
typedef struct {
  PetscInt a, b, family;
} Pair;

/* a spring in its block's numbering */
typedef struct {
  PetscInt index, a, b, family;
} Spring;

/* by ends only: the sort is stable, and the edges arrive in face order (the blocks in rank order,
   each block's faces in order), so equal ends stay in the order of their faces */
static int CompareFaceEdges(const void *x, const void *y, void *ctx)
{
  const FaceEdge *e = (const FaceEdge *)x, *g = (const FaceEdge *)y;

  if (e->a != g->a) return e->a < g->a ? -1 : 1;
  return e->b < g->b ? -1 : e->b > g->b;
}

static int ComparePairs(const void *x, const void *y, void *ctx)
{
  const Pair *p = (const Pair *)x, *q = (const Pair *)y;

  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  if (p->b != q->b) return p->b < q->b ? -1 : 1;
  return p->family < q->family ? -1 : p->family > q->family;
}

/* The neighbour of corner w along the face's boundary that is not the other end of edge e */
static PetscInt OtherNeighbour(const FaceEdge *e, PetscInt w)
{
  const PetscInt *c = e->corner, n = ObjFaceSize(c);

  return w == c[e->k] ? c[(e->k + n - 1) % n] : c[(e->k + 2) % n];
}

static PetscBool SameVertices(const FaceEdge *A, const FaceEdge *B)
{
  const PetscInt n = ObjFaceSize(A->corner);

  if (ObjFaceSize(B->corner) != n) return PETSC_FALSE;
  /* no face repeats a vertex: the same set when each corner of one is a corner of the other */
  for (PetscInt k = 0; k < n; k++) {
    PetscBool found = PETSC_FALSE;

    for (PetscInt l = 0; l < n; l++) found = (PetscBool)(found || A->corner[k] == B->corner[l]);
    if (!found) return PETSC_FALSE;
  }
  return PETSC_TRUE;
}

/* pairs to send: to the block of the lower end */
typedef struct {
  Pair        *pair;
  PetscMPIInt *dest;
  PetscInt     n, cap;
} PairList;

static PetscErrorCode AddPair(const ObjFile *obj, PairList *list, PetscInt a, PetscInt b, PetscInt family)
{
  PetscFunctionBegin;
  if (list->n == list->cap) {
    list->cap = PetscMax(1024, 2 * list->cap);
    PetscCall(PetscRealloc(list->cap * sizeof(Pair), &list->pair));
    PetscCall(PetscRealloc(list->cap * sizeof(PetscMPIInt), &list->dest));
  }
  list->pair[list->n].a      = PetscMin(a, b);
  list->pair[list->n].b      = PetscMax(a, b);
  list->pair[list->n].family = family;
  list->dest[list->n++]      = ClothBlockOwner(obj->nv_global, obj->size, PetscMin(a, b));
  PetscFunctionReturn(0);
}

/* The faces' edges at their lower vertices' blocks: structural and bending candidates, and the
   rejection of non-manifold edges and faces given twice (the first in edge order is reported) */
static PetscErrorCode EdgeSprings(ObjFile *obj, PairList *list)
{
  FaceEdge    *send, *fe;
  PetscMPIInt *dest;
  PetscInt     nsend = 0, nfe;
  char         where[PETSC_MAX_PATH_LEN + 64];

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(4 * obj->nf, &send, 4 * obj->nf, &dest));
  for (PetscInt f = 0; f < obj->nf; f++) {
    const PetscInt *c = &obj->corner[4 * f], n = ObjFaceSize(c);

    for (PetscInt k = 0; k < n; k++, nsend++) {
      const PetscBool up = (PetscBool)(c[k] < c[(k + 1) % n]);

      send[nsend].a    = PetscMin(c[k], c[(k + 1) % n]);
      send[nsend].b    = PetscMax(c[k], c[(k + 1) % n]);
      send[nsend].face = obj->f0 + f;
      send[nsend].k    = k;
      send[nsend].line = obj->fline[f];
      send[nsend].tag  = obj->ftag ? obj->ftag[f] : -1;
      send[nsend].na   = ObjCornerNumber(obj, f, up ? k : (k + 1) % n);
      send[nsend].nb   = ObjCornerNumber(obj, f, up ? (k + 1) % n : k);
      for (PetscInt l = 0; l < 4; l++) send[nsend].corner[l] = c[l];
      dest[nsend] = ClothBlockOwner(obj->nv_global, obj->size, send[nsend].a);
    }
    if (n == 4) {
      PetscCall(AddPair(obj, list, c[0], c[2], CLOTH_SHEAR));
      PetscCall(AddPair(obj, list, c[1], c[3], CLOTH_SHEAR));
    }
  }
  PetscCall(ClothExchange(obj->comm, nsend, dest, sizeof(FaceEdge), send, &nfe, &fe));
  PetscCall(PetscFree2(send, dest));
  if (nfe > 1) PetscCall(PetscTimSort(nfe, fe, sizeof(FaceEdge), CompareFaceEdges, NULL)); /* PETSc 3.18's crashes on an empty array */
  for (PetscInt g0 = 0, g1; g0 < nfe && !ObjFailed(obj); g0 = g1) {
    const PetscInt a = fe[g0].a, b = fe[g0].b;

    for (g1 = g0 + 1; g1 < nfe && fe[g1].a == a && fe[g1].b == b; g1++) { }
    if (g1 - g0 > 2) {
      const FaceEdge *E = &fe[g0];

      PetscCall(ObjFaceWhere(obj, E[2].line, E[2].tag, where, sizeof(where)));
      PetscCall(ObjFail(obj, a, b, PETSC_ERR_FILE_UNEXPECTED,
                        "%sthe edge between %s %" PetscInt_FMT " and %" PetscInt_FMT " is in %" PetscInt_FMT " faces (%s %" PetscInt_FMT ", %" PetscInt_FMT
                        ", %" PetscInt_FMT "%s): non-manifold edges are rejected",
                        where, ObjVertexNoun(obj, PETSC_TRUE), E->na, E->nb, g1 - g0, ObjFaceNoun(obj, PETSC_TRUE), ObjFaceNumber(obj, E[0].line, E[0].tag),
                        ObjFaceNumber(obj, E[1].line, E[1].tag), ObjFaceNumber(obj, E[2].line, E[2].tag), g1 - g0 > 3 ? ", ..." : ""));
      break;
    }
    PetscCall(AddPair(obj, list, a, b, CLOTH_STRUCTURAL));
    if (g1 - g0 == 2) {
      const FaceEdge *A = &fe[g0], *B = &fe[g0 + 1];

      if (SameVertices(A, B)) {
        PetscCall(ObjFaceWhere(obj, B->line, B->tag, where, sizeof(where)));
        PetscCall(ObjFail(obj, a, b, PETSC_ERR_FILE_UNEXPECTED, "%sthis face has the same %s as %s %" PetscInt_FMT ": a face given twice", where,
                          ObjVertexNoun(obj, PETSC_TRUE), obj->source == OBJ_SOURCE_OBJ ? "the face on line" : ObjFaceNoun(obj, PETSC_FALSE),
                          ObjFaceNumber(obj, A->line, A->tag)));
        break;
      }
      for (PetscInt e = 0; e < 2; e++) {
        const PetscInt w = e ? b : a, p = OtherNeighbour(A, w), q = OtherNeighbour(B, w);

        if (p != q) PetscCall(AddPair(obj, list, p, q, CLOTH_BENDING));
      }
    }
  }
  PetscCall(PetscFree(fe));
  PetscCall(ObjRaise(obj));
  PetscFunctionReturn(0);
}

/* Collective: the mesh's springs, this rank's block of them (structural before shear before
   bending, each family by its ends), each pair of particles at most once */
PetscErrorCode ObjBuildSprings(ObjFile *obj, ClothMesh *mesh)
{
  PairList       list = {0};
  Pair          *pairs;
  Spring        *send, *got;
  PetscMPIInt   *dest;
  PetscInt       npairs, nkept = 0, count[CLOTH_NUM_FAMILIES] = {0}, before[CLOTH_NUM_FAMILIES], total[CLOTH_NUM_FAMILIES], offset[CLOTH_NUM_FAMILIES], n;
  PetscErrorCode ierr;

  PetscFunctionBegin;
  ierr = EdgeSprings(obj, &list);
  if (!ierr) ierr = ClothExchange(obj->comm, list.n, list.dest, sizeof(Pair), list.pair, &npairs, &pairs);
  PetscCall(PetscFree(list.pair));
  PetscCall(PetscFree(list.dest));
  PetscCall(ierr);
  /* each pair once, its first family kept */
  if (npairs > 1) PetscCall(PetscTimSort(npairs, pairs, sizeof(Pair), ComparePairs, NULL));
  for (PetscInt k = 0; k < npairs; k++)
    if (!nkept || pairs[k].a != pairs[nkept - 1].a || pairs[k].b != pairs[nkept - 1].b) pairs[nkept++] = pairs[k];
  for (PetscInt k = 0; k < nkept; k++) count[pairs[k].family]++;
  /* a family's springs are numbered by their lower end, and the blocks hold the ends in rank order */
  PetscCallMPI(MPI_Scan(count, before, CLOTH_NUM_FAMILIES, MPIU_INT, MPI_SUM, obj->comm));
  PetscCallMPI(MPIU_Allreduce(count, total, CLOTH_NUM_FAMILIES, MPIU_INT, MPI_SUM, obj->comm));
  mesh->ns_global = 0;
  for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++) {
    offset[f] = mesh->ns_global + before[f] - count[f];
    mesh->ns_global += total[f];
  }
  PetscCall(PetscMalloc2(nkept, &send, nkept, &dest));
  for (PetscInt k = 0; k < nkept; k++) {
    send[k].index  = offset[pairs[k].family]++;
    send[k].a      = pairs[k].a;
    send[k].b      = pairs[k].b;
    send[k].family = pairs[k].family;
    dest[k]        = ClothBlockOwner(mesh->ns_global, obj->size, send[k].index);
  }
  PetscCall(PetscFree(pairs));
  PetscCall(ClothExchange(obj->comm, nkept, dest, sizeof(Spring), send, &n, &got));
  PetscCall(PetscFree2(send, dest));
  PetscCall(ClothMeshBlock(obj->comm, mesh->ns_global, &mesh->s0, &mesh->ns));
  PetscCheck(n == mesh->ns, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Block of %" PetscInt_FMT " springs received %" PetscInt_FMT, mesh->ns, n);
  PetscCall(PetscMalloc2(2 * n, &mesh->ends, n, &mesh->family));
  /* the block's indices are s0 .. s0 + ns - 1, each once: each spring goes to its place */
  for (PetscInt k = 0; k < n; k++) {
    const PetscInt at = got[k].index - mesh->s0;

    mesh->ends[2 * at]     = got[k].a;
    mesh->ends[2 * at + 1] = got[k].b;
    mesh->family[at]       = (ClothSpringFamily)got[k].family;
  }
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}
