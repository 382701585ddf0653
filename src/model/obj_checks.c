/* The checks of a mesh source's blocks (an OBJ or Gmsh file, ClothSetFaces' arrays): every corner
   names a vertex, once per face; every face has an area; no two vertices closer than the merge
   tolerance; every vertex in a face. Each reports the first offence in the order a whole-file
   reader would find it, in the source's words (obj_where.c). */
#include "obj_file.h"
#include "parallel/parallel.h"

/* a face whose area is at most this fraction of its longest edge squared has no area */
#define DEGENERATE_AREA 1e-10

/* "3 4 5" or "3 4 5 6": this rank's face f's vertices as the source numbers them, for messages */
static PetscErrorCode FaceVertices(const ObjFile *obj, PetscInt f, char buf[], size_t size)
{
  PetscInt n[4];

  PetscFunctionBegin;
  for (PetscInt k = 0; k < 4; k++) n[k] = ObjCornerNumber(obj, f, k);
  if (ObjFaceSize(&obj->corner[4 * f]) == 3) PetscCall(PetscSNPrintf(buf, size, "%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, n[0], n[1], n[2]));
  else PetscCall(PetscSNPrintf(buf, size, "%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, n[0], n[1], n[2], n[3]));
  PetscFunctionReturn(0);
}

/* Collective: every corner names a vertex of the file, once per face; then the corners'
   positions are fetched from their blocks (obj->cornerX) and every face must have an area */
PetscErrorCode ObjCheckFaces(ObjFile *obj)
{
  char      buf[128], where[PETSC_MAX_PATH_LEN + 64];
  PetscInt *index;

  PetscFunctionBegin;
  for (PetscInt f = 0; f < obj->nf && !ObjFailed(obj); f++) {
    const PetscInt *c = &obj->corner[4 * f], n = ObjFaceSize(c), line = obj->fline[f];

    PetscCall(ObjFaceWhere(obj, line, obj->ftag ? obj->ftag[f] : -1, where, sizeof(where)));
    /* only an OBJ file can point past its vertices: a Gmsh file's tags are resolved, and ClothSetFaces checks its arrays */
    for (PetscInt k = 0; k < n && !ObjFailed(obj); k++)
      if (c[k] >= obj->nv_global)
        PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, "%svertex index %" PetscInt_FMT " is out of range: the file has %" PetscInt_FMT " vertices",
                          where, c[k] + 1, obj->nv_global));
    for (PetscInt k = 0; k < n && !ObjFailed(obj); k++)
      for (PetscInt l = k + 1; l < n && !ObjFailed(obj); l++)
        if (c[k] == c[l])
          PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, "%sdegenerate face: %s %" PetscInt_FMT " appears twice", where,
                            ObjVertexNoun(obj, PETSC_FALSE), ObjCornerNumber(obj, f, k)));
  }
  PetscCall(ObjRaise(obj));

  PetscCall(PetscMalloc1(4 * obj->nf, &index));
  for (PetscInt f = 0; f < obj->nf; f++)
    for (PetscInt k = 0; k < 4; k++) index[4 * f + k] = obj->corner[4 * f + k] >= 0 ? obj->corner[4 * f + k] : obj->corner[4 * f];
  PetscCall(PetscMalloc1(12 * obj->nf, &obj->cornerX));
  PetscCall(ClothFetch(obj->comm, obj->nv, obj->nv_global, 3 * sizeof(PetscReal), obj->X, 4 * obj->nf, index, obj->cornerX));
  PetscCall(PetscFree(index));

  for (PetscInt f = 0; f < obj->nf && !ObjFailed(obj); f++) {
    const PetscInt  *c = &obj->corner[4 * f], n = ObjFaceSize(c);
    const PetscReal *X       = &obj->cornerX[12 * f];
    PetscReal        longest = 0, area = ObjFaceArea(n, X);

    for (PetscInt k = 0; k < n; k++) longest = PetscMax(longest, ObjDistance(&X[3 * k], &X[3 * ((k + 1) % n)]));
    /* a quad with three corners in a line has a vector area but is a triangle: check each corner */
    for (PetscInt k = 0; n == 4 && k < n; k++) area = PetscMin(area, ObjTriangleArea(&X[3 * ((k + 3) % 4)], &X[3 * k], &X[3 * ((k + 1) % 4)]));
    if (area > DEGENERATE_AREA * longest * longest) continue;
    PetscCall(FaceVertices(obj, f, buf, sizeof(buf)));
    PetscCall(ObjFaceWhere(obj, obj->fline[f], obj->ftag ? obj->ftag[f] : -1, where, sizeof(where)));
    PetscCall(ObjFail(obj, obj->fline[f], 0, PETSC_ERR_FILE_UNEXPECTED, "%sdegenerate face of %s %s: no area (%g, with a longest edge of %g)", where,
                      ObjVertexNoun(obj, PETSC_TRUE), buf, (double)area, (double)longest));
  }
  PetscCall(ObjRaise(obj));
  PetscFunctionReturn(0);
}

/* a vertex as the duplicate search sees it */
typedef struct {
  PetscReal proj, x[3];
  PetscInt  index, line, tag, halo; /* tag: Gmsh's node tag; halo: sent from the next slab, for the pairs across the border */
} SlabItem;

/* No two vertices closer than rtol x the bounding-box diagonal. The vertices are sorted along a
   direction no grid lines up with, so that the vertices near one another are near in the order
   too and only a few neighbours in it need a look; across ranks the order is cut into slabs, one
   per rank, each also given the next slabs' vertices within the window of its border. */
static PetscErrorCode CheckDuplicates(ObjFile *obj, PetscReal rtol)
{
  const PetscReal d[3] = {0.8164965809, 0.4622501635, 0.3459981844};
  PetscReal       box[6], diag, tol, window, range[2], width, *proj;
  SlabItem       *send, *items;
  PetscInt       *perm;
  PetscMPIInt    *dest;
  PetscInt        nsend = 0, n, cap = 2 * obj->nv + 1;
  char            where[PETSC_MAX_PATH_LEN + 64], other[64];

  PetscFunctionBegin;
  for (PetscInt k = 0; k < 3; k++) box[k] = box[3 + k] = PETSC_MAX_REAL; /* lows, and minus the highs */
  for (PetscInt p = 0; p < obj->nv; p++)
    for (PetscInt k = 0; k < 3; k++) {
      box[k]     = PetscMin(box[k], obj->X[3 * p + k]);
      box[3 + k] = PetscMin(box[3 + k], -obj->X[3 * p + k]);
    }
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, box, 6, MPIU_REAL, MPI_MIN, obj->comm));
  {
    const PetscReal hi[3] = {-box[3], -box[4], -box[5]};

    diag = ObjDistance(box, hi);
  }
  tol      = rtol * diag;
  window   = tol * PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * (1 + 1e-12);
  range[0] = range[1] = PETSC_MAX_REAL;
  for (PetscInt p = 0; p < obj->nv; p++) {
    const PetscReal proj = d[0] * obj->X[3 * p] + d[1] * obj->X[3 * p + 1] + d[2] * obj->X[3 * p + 2];

    range[0] = PetscMin(range[0], proj);
    range[1] = PetscMin(range[1], -proj);
  }
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, range, 2, MPIU_REAL, MPI_MIN, obj->comm));
  width = (-range[1] - range[0]) / obj->size;

  PetscCall(PetscMalloc2(cap, &send, cap, &dest));
  for (PetscInt p = 0; p < obj->nv; p++) {
    const PetscReal proj = d[0] * obj->X[3 * p] + d[1] * obj->X[3 * p + 1] + d[2] * obj->X[3 * p + 2];
    /* the slab of a projection, and of the lowest one within the window below it */
#define SLAB(v) ((PetscMPIInt)(width > 0 ? PetscMax(0, PetscMin(obj->size - 1, PetscFloorReal(((v)-range[0]) / width))) : 0))
    const PetscMPIInt own = SLAB(proj), low = SLAB(proj - window);
#undef SLAB

    for (PetscMPIInt r = low; r <= own; r++) {
      if (nsend == cap) {
        cap *= 2;
        PetscCall(PetscRealloc(cap * sizeof(SlabItem), &send));
        PetscCall(PetscRealloc(cap * sizeof(PetscMPIInt), &dest));
      }
      send[nsend].proj = proj;
      for (PetscInt k = 0; k < 3; k++) send[nsend].x[k] = obj->X[3 * p + k];
      send[nsend].index = obj->v0 + p;
      send[nsend].line  = obj->vline[p];
      send[nsend].tag   = obj->vtag ? obj->vtag[p] : -1;
      send[nsend].halo  = r < own;
      dest[nsend++]     = r;
    }
  }
  PetscCall(ClothExchange(obj->comm, nsend, dest, sizeof(SlabItem), send, &n, &items));
  PetscCall(PetscFree2(send, dest));
  /* sorted by projection through a permutation; a slab's own vertices all project below the
     halo's, so they come first */
  PetscCall(PetscMalloc2(n, &proj, n, &perm));
  for (PetscInt k = 0; k < n; k++) {
    proj[k] = items[k].proj;
    perm[k] = k;
  }
  PetscCall(PetscSortRealWithArrayInt(n, proj, perm));
  for (PetscInt i = 0; i < n && !ObjFailed(obj); i++) {
    if (items[perm[i]].halo) continue;
    for (PetscInt j = i + 1; j < n && proj[j] - proj[i] <= window && !ObjFailed(obj); j++) {
      const SlabItem *u = &items[perm[i]], *w = &items[perm[j]];
      const SlabItem *p = u->index < w->index ? u : w, *q = p == u ? w : u;
      const PetscReal dist = ObjDistance(p->x, q->x);

      if (dist > tol) continue;
      PetscCall(ObjVertexWhere(obj, q->line, where, sizeof(where)));
      if (obj->source == OBJ_SOURCE_ARRAYS) other[0] = 0;
      else PetscCall(PetscSNPrintf(other, sizeof(other), " (line %" PetscInt_FMT ")", p->line));
      PetscCall(ObjFail(obj, obj->rank, i, PETSC_ERR_FILE_UNEXPECTED,
                        "%s%s %" PetscInt_FMT " is %g from %s %" PetscInt_FMT
                        "%s, within -hc_mesh_merge_tolerance %g of the bounding-box diagonal %g: duplicate %s (merge them)",
                        where, ObjVertexNoun(obj, PETSC_FALSE), ObjVertexNumber(obj, q->index, q->tag), (double)dist, ObjVertexNoun(obj, PETSC_FALSE),
                        ObjVertexNumber(obj, p->index, p->tag), other, (double)rtol, (double)diag, ObjVertexNoun(obj, PETSC_TRUE)));
    }
  }
  PetscCall(PetscFree2(proj, perm));
  PetscCall(PetscFree(items));
  PetscCall(ObjRaise(obj));
  PetscFunctionReturn(0);
}

/* Every vertex is a corner of some face: the corners are sent to their vertices' blocks */
static PetscErrorCode CheckUsed(ObjFile *obj)
{
  PetscInt    *corners, *got, n, m = 0;
  PetscMPIInt *dest;
  PetscBool   *used;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(4 * obj->nf, &corners, 4 * obj->nf, &dest));
  for (PetscInt f = 0; f < obj->nf; f++)
    for (PetscInt k = 0; k < ObjFaceSize(&obj->corner[4 * f]); k++) {
      corners[m] = obj->corner[4 * f + k];
      dest[m++]  = ClothBlockOwner(obj->nv_global, obj->size, obj->corner[4 * f + k]);
    }
  PetscCall(ClothExchange(obj->comm, m, dest, sizeof(PetscInt), corners, &n, &got));
  PetscCall(PetscFree2(corners, dest));
  PetscCall(PetscCalloc1(obj->nv, &used));
  for (PetscInt k = 0; k < n; k++) used[got[k] - obj->v0] = PETSC_TRUE;
  PetscCall(PetscFree(got));
  for (PetscInt p = 0; p < obj->nv && !ObjFailed(obj); p++)
    if (!used[p]) {
      char where[PETSC_MAX_PATH_LEN + 64];

      PetscCall(ObjVertexWhere(obj, obj->vline[p], where, sizeof(where)));
      PetscCall(ObjFail(obj, obj->v0 + p, 0, PETSC_ERR_FILE_UNEXPECTED, "%s%s %" PetscInt_FMT " is in no face: a particle would hang loose (remove it)", where,
                        ObjVertexNoun(obj, PETSC_FALSE), ObjVertexNumber(obj, obj->v0 + p, obj->vtag ? obj->vtag[p] : -1)));
    }
  PetscCall(PetscFree(used));
  PetscCall(ObjRaise(obj));
  PetscFunctionReturn(0);
}

/* Collective: no duplicate vertices (within rtol of the bounding-box diagonal), none unused */
PetscErrorCode ObjCheckVertices(ObjFile *obj, PetscReal rtol)
{
  PetscFunctionBegin;
  PetscCall(CheckDuplicates(obj, rtol));
  PetscCall(CheckUsed(obj));
  PetscFunctionReturn(0);
}
