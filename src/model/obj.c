/* Mesh source: a Wavefront OBJ file of triangles and quads (docs/meshes.md).

   Every rank reads the whole file and builds the same mesh, as every rank builds the grid.
   Particle p is the file's vertex p + 1 (OBJ counts from 1), pins come from -hc_pin_indices.
   Springs, each pair of particles at most once (structural before shear before bending):
     structural: every edge of a face;
     shear: both diagonals of every quad;
     bending: across every edge shared by two faces A and B, for each end w of the edge, w's other
       neighbour in A (its neighbour along A's boundary that is not the edge's other end) joined
       to w's other neighbour in B. Across two triangles that is the one spring between the
       corners opposite the edge; across two quads of a grid, the grid's skip-one springs.
   Mass: each face gives each of its corners an equal share of its area (or -hc_mass each).
   Display faces: the quads of an all-quad mesh, else triangles (quads split along corners 0-2).
   A bad file stops with a message that names the file and the line; messages number vertices
   as the file does, from 1. */
#include "model.h"
#include <errno.h>

/* where a message points: the file and the line */
#define AT "-hc_mesh %s, line %" PetscInt_FMT ": "
/* a face whose area is at most this fraction of its longest edge squared has no area */
#define DEGENERATE_AREA 1e-10
#define WHITESPACE      " \t\r\v\f"

typedef struct {
  const char *path;
  MPI_Comm    comm;
  PetscInt    nv, maxv, nf, maxf;
  PetscReal  *X;      /* 3 per vertex */
  PetscInt   *vline;  /* the line of each vertex */
  PetscInt   *corner; /* 4 per face, 0-based; a triangle's fourth is -1 */
  PetscInt   *fline;  /* the line of each face */
  PetscInt   *fgroup; /* the group of each face, -1 for none */
  char      **groups; /* the names of `g` lines, in order of first appearance */
  PetscInt    ngroups, maxgroups, current;
  /* the reader's scratch: here, so that ObjFileDestroy frees it whichever check stops the reader */
  char       *text;
  PetscReal  *proj;
  PetscInt   *perm;
  PetscBool  *used;
  void       *edges, *pairs;
} ObjFile;

/* the edge from corner k to corner k + 1 of a face, ends sorted */
typedef struct {
  PetscInt a, b, face, k;
} FaceEdge;

/* a spring candidate, ends sorted */
typedef struct {
  PetscInt a, b, family;
} Pair;

static inline PetscInt FaceSize(const ObjFile *obj, PetscInt f)
{
  return obj->corner[4 * f + 3] < 0 ? 3 : 4;
}

static int CompareFaceEdges(const void *x, const void *y)
{
  const FaceEdge *e = (const FaceEdge *)x, *g = (const FaceEdge *)y;

  if (e->a != g->a) return e->a < g->a ? -1 : 1;
  if (e->b != g->b) return e->b < g->b ? -1 : 1;
  if (e->face != g->face) return e->face < g->face ? -1 : 1;
  return e->k < g->k ? -1 : e->k > g->k;
}

static int ComparePairs(const void *x, const void *y)
{
  const Pair *p = (const Pair *)x, *q = (const Pair *)y;

  if (p->a != q->a) return p->a < q->a ? -1 : 1;
  if (p->b != q->b) return p->b < q->b ? -1 : 1;
  return p->family < q->family ? -1 : p->family > q->family;
}

/* The whole file in memory, so that a bad line stops the reader without an open FILE left behind */
static PetscErrorCode ReadWholeFile(ObjFile *obj, size_t *len)
{
  FILE          *fp  = fopen(obj->path, "rb");
  size_t         cap = 1 << 16, n = 0, got;
  int            err;
  PetscErrorCode ierr;

  PetscFunctionBegin;
  PetscCheck(fp, obj->comm, PETSC_ERR_FILE_OPEN, "-hc_mesh %s: cannot open the mesh file: %s", obj->path, strerror(errno));
  ierr = PetscMalloc1(cap, &obj->text);
  while (!ierr && (got = fread(obj->text + n, 1, cap - 1 - n, fp)) > 0) {
    n += got;
    if (n == cap - 1) {
      cap *= 2;
      ierr = PetscRealloc(cap, &obj->text);
    }
  }
  err = ferror(fp) ? errno : 0;
  fclose(fp);
  PetscCall(ierr);
  PetscCheck(!err, obj->comm, PETSC_ERR_FILE_READ, "-hc_mesh %s: cannot read the mesh file: %s", obj->path, strerror(err));
  obj->text[n] = 0;
  *len         = n;
  PetscFunctionReturn(0);
}

/* A signed decimal integer at s and the first character after it; false if there is none */
static PetscBool ParseInteger(const char *s, PetscInt *value, const char **end)
{
  char *e;
  long  v;

  errno = 0;
  v     = strtol(s, &e, 10);
  *end  = e;
  if (e == s || errno == ERANGE || v > PETSC_MAX_INT || v < -PETSC_MAX_INT) return PETSC_FALSE;
  *value = (PetscInt)v;
  return PETSC_TRUE;
}

/* One corner of an f line: i, i/t, i//n or i/t/n. Texture and normal indices are checked for
   form only (they are ignored). A positive index may point past the vertices read so far (it is
   checked once the whole file is read); a negative one counts back from the last vertex read. */
static PetscErrorCode ParseCorner(ObjFile *obj, PetscInt line, const char *tok, PetscInt *vertex)
{
  const char *s;
  PetscInt    i, t;
  PetscBool   ok;

  PetscFunctionBegin;
  ok = ParseInteger(tok, &i, &s);
  if (ok && *s == '/') {
    s++;
    if (*s != '/') ok = ParseInteger(s, &t, &s);
    if (ok && *s == '/') ok = ParseInteger(s + 1, &t, &s);
  }
  PetscCheck(ok && !*s, obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "face corner '%s' is not a vertex reference (i, i/t, i//n or i/t/n)", obj->path, line, tok);
  PetscCheck(i != 0, obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "vertex index 0 in face corner '%s': OBJ indices start at 1", obj->path, line, tok);
  if (i > 0) *vertex = i - 1;
  else {
    PetscCheck(obj->nv + i >= 0, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
               AT "relative vertex index %" PetscInt_FMT " points before the first vertex (%" PetscInt_FMT " vertices so far)", obj->path, line, i, obj->nv);
    *vertex = obj->nv + i;
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode ParseVertex(ObjFile *obj, PetscInt line, char **save)
{
  PetscReal c[6];
  PetscInt  n = 0;

  PetscFunctionBegin;
  for (char *tok; (tok = strtok_r(NULL, WHITESPACE, save)); n++) {
    char *end;

    PetscCheck(n < 6, obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "a vertex takes x y z, x y z w or x y z r g b: more than 6 values", obj->path, line);
    c[n] = strtod(tok, &end);
    PetscCheck(end != tok && !*end, obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "vertex coordinate '%s' is not a number", obj->path, line, tok);
    PetscCheck(n >= 3 || !PetscIsInfOrNanReal(c[n]), obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "vertex coordinate '%s' is not finite", obj->path, line, tok);
  }
  PetscCheck(n == 3 || n == 4 || n == 6, obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "a vertex takes x y z, x y z w or x y z r g b, not %" PetscInt_FMT " values",
             obj->path, line, n);
  if (obj->nv == obj->maxv) {
    obj->maxv = PetscMax(1024, 2 * obj->maxv);
    PetscCall(PetscRealloc(3 * obj->maxv * sizeof(PetscReal), &obj->X));
    PetscCall(PetscRealloc(obj->maxv * sizeof(PetscInt), &obj->vline));
  }
  for (PetscInt k = 0; k < 3; k++) obj->X[3 * obj->nv + k] = c[k];
  obj->vline[obj->nv++] = line;
  PetscFunctionReturn(0);
}

static PetscErrorCode ParseFace(ObjFile *obj, PetscInt line, char **save)
{
  PetscInt c[4] = {-1, -1, -1, -1}, n = 0;

  PetscFunctionBegin;
  /* count every corner first, so that a polygon's message says how many it has */
  for (char *tok; (tok = strtok_r(NULL, WHITESPACE, save)); n++)
    if (n < 4) PetscCall(ParseCorner(obj, line, tok, &c[n]));
  PetscCheck(n <= 4, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
             AT "a face of %" PetscInt_FMT " vertices: only triangles and quads are supported (split it into them)", obj->path, line, n);
  PetscCheck(n >= 3, obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "a face needs 3 or 4 vertices, not %" PetscInt_FMT, obj->path, line, n);
  if (obj->nf == obj->maxf) {
    obj->maxf = PetscMax(1024, 2 * obj->maxf);
    PetscCall(PetscRealloc(4 * obj->maxf * sizeof(PetscInt), &obj->corner));
    PetscCall(PetscRealloc(obj->maxf * sizeof(PetscInt), &obj->fline));
    PetscCall(PetscRealloc(obj->maxf * sizeof(PetscInt), &obj->fgroup));
  }
  obj->fgroup[obj->nf] = obj->current;
  for (PetscInt k = 0; k < 4; k++) obj->corner[4 * obj->nf + k] = c[k];
  obj->fline[obj->nf++] = line;
  PetscFunctionReturn(0);
}

/* `g name ...`: the faces that follow belong to the group of the first name (`g` alone: none);
   regions take their materials by group name (-hc_region<r>_group) */
static PetscErrorCode ParseGroup(ObjFile *obj, char **save)
{
  const char *name = strtok_r(NULL, WHITESPACE, save);
  PetscInt    g;

  PetscFunctionBegin;
  obj->current = -1;
  if (!name) PetscFunctionReturn(0);
  for (g = 0; g < obj->ngroups; g++)
    if (!strcmp(obj->groups[g], name)) break;
  if (g == obj->ngroups) {
    if (obj->ngroups == obj->maxgroups) {
      obj->maxgroups = PetscMax(8, 2 * obj->maxgroups);
      PetscCall(PetscRealloc(obj->maxgroups * sizeof(char *), &obj->groups));
    }
    PetscCall(PetscStrallocpy(name, &obj->groups[obj->ngroups++]));
  }
  obj->current = g;
  PetscFunctionReturn(0);
}

static PetscErrorCode Parse(ObjFile *obj, PetscInt *nlines)
{
  char    *text, *line, *next;
  size_t   len    = 0;
  PetscInt lineno = 0;

  PetscFunctionBegin;
  PetscCall(ReadWholeFile(obj, &len));
  text = obj->text;
  for (line = text; line < text + len; line = next) {
    char     *end = (char *)memchr(line, '\n', (size_t)(text + len - line)), *hash, *key, *save = NULL;
    PetscBool ignored;

    next = end ? end + 1 : text + len;
    if (end) *end = 0;
    lineno++;
    if ((hash = strchr(line, '#'))) *hash = 0;
    if (!(key = strtok_r(line, WHITESPACE, &save))) continue;
    if (!strcmp(key, "v")) PetscCall(ParseVertex(obj, lineno, &save));
    else if (!strcmp(key, "f")) PetscCall(ParseFace(obj, lineno, &save));
    else if (!strcmp(key, "g")) PetscCall(ParseGroup(obj, &save));
    else {
      /* texture coordinates, normals, objects, smoothing and materials: kept for nothing */
      PetscCall(PetscStrInList(key, "vt,vn,o,s,usemtl,mtllib", ',', &ignored));
      PetscCheck(ignored, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
                 AT "unknown or unsupported keyword '%s' (this reader knows v, f, vt, vn, g, o, s, usemtl, mtllib)", obj->path, lineno, key);
    }
  }
  PetscCall(PetscFree(obj->text));
  *nlines = lineno;
  PetscFunctionReturn(0);
}

static PetscReal TriangleArea(const PetscReal *a, const PetscReal *b, const PetscReal *c)
{
  const PetscReal u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const PetscReal n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};

  return 0.5 * PetscSqrtReal(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
}

/* A triangle's area; a quad's vector area, half the cross product of its diagonals (its area
   when it is flat) */
static PetscReal FaceArea(const ObjFile *obj, PetscInt f)
{
  const PetscInt  *c = &obj->corner[4 * f];
  const PetscReal *X = obj->X;

  if (FaceSize(obj, f) == 3) return TriangleArea(&X[3 * c[0]], &X[3 * c[1]], &X[3 * c[2]]);
  {
    const PetscReal p[3] = {X[3 * c[2]] - X[3 * c[0]], X[3 * c[2] + 1] - X[3 * c[0] + 1], X[3 * c[2] + 2] - X[3 * c[0] + 2]};
    const PetscReal q[3] = {X[3 * c[3]] - X[3 * c[1]], X[3 * c[3] + 1] - X[3 * c[1] + 1], X[3 * c[3] + 2] - X[3 * c[1] + 2]};
    const PetscReal n[3] = {p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]};

    return 0.5 * PetscSqrtReal(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  }
}

static PetscReal Distance(const PetscReal *a, const PetscReal *b)
{
  return PetscSqrtReal(PetscSqr(a[0] - b[0]) + PetscSqr(a[1] - b[1]) + PetscSqr(a[2] - b[2]));
}

/* "3 4 5" or "3 4 5 6": a face's vertices as the file numbers them, for messages */
static PetscErrorCode FaceVertices(const ObjFile *obj, PetscInt f, char buf[], size_t size)
{
  const PetscInt *c = &obj->corner[4 * f];

  PetscFunctionBegin;
  if (FaceSize(obj, f) == 3) PetscCall(PetscSNPrintf(buf, size, "%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, c[0] + 1, c[1] + 1, c[2] + 1));
  else PetscCall(PetscSNPrintf(buf, size, "%" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT, c[0] + 1, c[1] + 1, c[2] + 1, c[3] + 1));
  PetscFunctionReturn(0);
}

/* Every corner names a vertex of the file, once per face, and every face has an area */
static PetscErrorCode CheckFaces(const ObjFile *obj)
{
  char buf[128];

  PetscFunctionBegin;
  for (PetscInt f = 0; f < obj->nf; f++) {
    const PetscInt *c = &obj->corner[4 * f], n = FaceSize(obj, f), line = obj->fline[f];

    for (PetscInt k = 0; k < n; k++)
      PetscCheck(c[k] < obj->nv, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
                 AT "vertex index %" PetscInt_FMT " is out of range: the file has %" PetscInt_FMT " vertices", obj->path, line, c[k] + 1, obj->nv);
    for (PetscInt k = 0; k < n; k++)
      for (PetscInt l = k + 1; l < n; l++)
        PetscCheck(c[k] != c[l], obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "degenerate face: vertex %" PetscInt_FMT " appears twice", obj->path, line, c[k] + 1);
  }
  for (PetscInt f = 0; f < obj->nf; f++) {
    const PetscInt *c = &obj->corner[4 * f], n = FaceSize(obj, f);
    PetscReal       longest = 0, area = FaceArea(obj, f);

    for (PetscInt k = 0; k < n; k++) longest = PetscMax(longest, Distance(&obj->X[3 * c[k]], &obj->X[3 * c[(k + 1) % n]]));
    /* a quad with three corners in a line has a vector area but is a triangle: check each corner */
    for (PetscInt k = 0; n == 4 && k < n; k++) area = PetscMin(area, TriangleArea(&obj->X[3 * c[(k + 3) % 4]], &obj->X[3 * c[k]], &obj->X[3 * c[(k + 1) % 4]]));
    if (area > DEGENERATE_AREA * longest * longest) continue;
    PetscCall(FaceVertices(obj, f, buf, sizeof(buf)));
    SETERRQ(obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "degenerate face of vertices %s: no area (%g, with a longest edge of %g)", obj->path, obj->fline[f], buf,
            (double)area, (double)longest);
  }
  PetscFunctionReturn(0);
}

/* No two vertices closer than tol x the bounding-box diagonal; every vertex in a face */
static PetscErrorCode CheckVertices(ObjFile *obj, PetscReal rtol)
{
  /* sorted along a direction no grid lines up with, the vertices near one another are near
     in the order too, and only a few neighbours in it need a look */
  const PetscReal d[3] = {0.8164965809, 0.4622501635, 0.3459981844};
  PetscReal       lo[3], hi[3], diag, tol, *proj, window;
  PetscInt       *perm;
  PetscBool      *used;

  PetscFunctionBegin;
  for (PetscInt k = 0; k < 3; k++) lo[k] = hi[k] = obj->X[k];
  for (PetscInt p = 0; p < obj->nv; p++)
    for (PetscInt k = 0; k < 3; k++) {
      lo[k] = PetscMin(lo[k], obj->X[3 * p + k]);
      hi[k] = PetscMax(hi[k], obj->X[3 * p + k]);
    }
  diag   = Distance(lo, hi);
  tol    = rtol * diag;
  window = tol * PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * (1 + 1e-12);
  PetscCall(PetscMalloc1(obj->nv, &obj->proj));
  PetscCall(PetscMalloc1(obj->nv, &obj->perm));
  PetscCall(PetscMalloc1(obj->nv, &obj->used));
  proj = obj->proj;
  perm = obj->perm;
  used = obj->used;
  for (PetscInt p = 0; p < obj->nv; p++) {
    proj[p] = d[0] * obj->X[3 * p] + d[1] * obj->X[3 * p + 1] + d[2] * obj->X[3 * p + 2];
    perm[p] = p;
    used[p] = PETSC_FALSE;
  }
  PetscCall(PetscSortRealWithPermutation(obj->nv, proj, perm));
  for (PetscInt i = 0; i < obj->nv; i++) {
    for (PetscInt j = i + 1; j < obj->nv && proj[perm[j]] - proj[perm[i]] <= window; j++) {
      const PetscInt  p = PetscMin(perm[i], perm[j]), q = PetscMax(perm[i], perm[j]);
      const PetscReal dist = Distance(&obj->X[3 * p], &obj->X[3 * q]);

      PetscCheck(dist > tol, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
                 AT "vertex %" PetscInt_FMT " is %g from vertex %" PetscInt_FMT " (line %" PetscInt_FMT
                    "), within -hc_mesh_merge_tolerance %g of the bounding-box diagonal %g: duplicate vertices (merge them)",
                 obj->path, obj->vline[q], q + 1, (double)dist, p + 1, obj->vline[p], (double)rtol, (double)diag);
    }
  }
  for (PetscInt f = 0; f < obj->nf; f++)
    for (PetscInt k = 0; k < FaceSize(obj, f); k++) used[obj->corner[4 * f + k]] = PETSC_TRUE;
  for (PetscInt p = 0; p < obj->nv; p++)
    PetscCheck(used[p], obj->comm, PETSC_ERR_FILE_UNEXPECTED, AT "vertex %" PetscInt_FMT " is in no face: a particle would hang loose (remove it)", obj->path,
               obj->vline[p], p + 1);
  PetscFunctionReturn(0);
}

/* The neighbour of corner w along the face's boundary that is not the other end of edge e */
static PetscInt OtherNeighbour(const ObjFile *obj, const FaceEdge *e, PetscInt w)
{
  const PetscInt *c = &obj->corner[4 * e->face], n = FaceSize(obj, e->face);

  return w == c[e->k] ? c[(e->k + n - 1) % n] : c[(e->k + 2) % n];
}

static PetscBool SameVertices(const ObjFile *obj, PetscInt f, PetscInt g)
{
  const PetscInt n = FaceSize(obj, f);

  if (FaceSize(obj, g) != n) return PETSC_FALSE;
  /* no face repeats a vertex: the same set when each corner of f is a corner of g */
  for (PetscInt k = 0; k < n; k++) {
    PetscBool found = PETSC_FALSE;

    for (PetscInt l = 0; l < n; l++) found = (PetscBool)(found || obj->corner[4 * f + k] == obj->corner[4 * g + l]);
    if (!found) return PETSC_FALSE;
  }
  return PETSC_TRUE;
}

static void AddPair(Pair *pairs, PetscInt *n, PetscInt a, PetscInt b, PetscInt family)
{
  pairs[*n].a      = PetscMin(a, b);
  pairs[*n].b      = PetscMax(a, b);
  pairs[*n].family = family;
  (*n)++;
}

/* Springs by family from the faces' edges (module comment); rejects non-manifold edges and faces given twice */
static PetscErrorCode BuildSprings(ObjFile *obj, ClothMesh *mesh)
{
  FaceEdge *fe;
  Pair     *pairs;
  PetscInt  nfe = 0, npairs = 0, nq = 0, nkept = 0;

  PetscFunctionBegin;
  for (PetscInt f = 0; f < obj->nf; f++) {
    nfe += FaceSize(obj, f);
    nq += FaceSize(obj, f) == 4;
  }
  PetscCall(PetscMalloc1(nfe, &fe));
  obj->edges = fe;
  PetscCall(PetscMalloc1(3 * nfe + 2 * nq, &pairs));
  obj->pairs = pairs;
  for (PetscInt f = 0, m = 0; f < obj->nf; f++) {
    const PetscInt *c = &obj->corner[4 * f], n = FaceSize(obj, f);

    for (PetscInt k = 0; k < n; k++, m++) {
      fe[m].a    = PetscMin(c[k], c[(k + 1) % n]);
      fe[m].b    = PetscMax(c[k], c[(k + 1) % n]);
      fe[m].face = f;
      fe[m].k    = k;
    }
    if (n == 4) {
      AddPair(pairs, &npairs, c[0], c[2], CLOTH_SHEAR);
      AddPair(pairs, &npairs, c[1], c[3], CLOTH_SHEAR);
    }
  }
  qsort(fe, (size_t)nfe, sizeof(FaceEdge), CompareFaceEdges);
  for (PetscInt g0 = 0, g1; g0 < nfe; g0 = g1) {
    const PetscInt a = fe[g0].a, b = fe[g0].b;

    for (g1 = g0 + 1; g1 < nfe && fe[g1].a == a && fe[g1].b == b; g1++) { }
    PetscCheck(g1 - g0 <= 2, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
               AT "the edge between vertices %" PetscInt_FMT " and %" PetscInt_FMT " is in %" PetscInt_FMT " faces (lines %" PetscInt_FMT ", %" PetscInt_FMT
                  ", %" PetscInt_FMT "%s): non-manifold edges are rejected",
               obj->path, obj->fline[fe[g0 + 2].face], a + 1, b + 1, g1 - g0, obj->fline[fe[g0].face], obj->fline[fe[g0 + 1].face], obj->fline[fe[g0 + 2].face],
               g1 - g0 > 3 ? ", ..." : "");
    AddPair(pairs, &npairs, a, b, CLOTH_STRUCTURAL);
    if (g1 - g0 == 2) {
      const FaceEdge *A = &fe[g0], *B = &fe[g0 + 1];

      PetscCheck(!SameVertices(obj, A->face, B->face), obj->comm, PETSC_ERR_FILE_UNEXPECTED,
                 AT "this face has the same vertices as the face on line %" PetscInt_FMT ": a face given twice", obj->path, obj->fline[B->face],
                 obj->fline[A->face]);
      for (PetscInt e = 0; e < 2; e++) {
        const PetscInt w = e ? b : a, p = OtherNeighbour(obj, A, w), q = OtherNeighbour(obj, B, w);

        if (p != q) AddPair(pairs, &npairs, p, q, CLOTH_BENDING);
      }
    }
  }
  /* each pair once, its first family kept */
  qsort(pairs, (size_t)npairs, sizeof(Pair), ComparePairs);
  for (PetscInt k = 0; k < npairs; k++)
    if (!nkept || pairs[k].a != pairs[nkept - 1].a || pairs[k].b != pairs[nkept - 1].b) pairs[nkept++] = pairs[k];
  mesh->ns = 0;
  PetscCall(PetscMalloc2(2 * nkept, &mesh->ends, nkept, &mesh->family));
  for (PetscInt family = 0; family < CLOTH_NUM_FAMILIES; family++)
    for (PetscInt k = 0; k < nkept; k++) {
      if (pairs[k].family != family) continue;
      mesh->ends[2 * mesh->ns]     = pairs[k].a;
      mesh->ends[2 * mesh->ns + 1] = pairs[k].b;
      mesh->family[mesh->ns++]     = (ClothSpringFamily)family;
    }
  PetscFunctionReturn(0);
}

/* Everything the reader holds (the group names only until the mesh takes them) */
static PetscErrorCode ObjFileDestroy(ObjFile *obj)
{
  PetscFunctionBegin;
  PetscCall(PetscFree(obj->X));
  PetscCall(PetscFree(obj->vline));
  PetscCall(PetscFree(obj->corner));
  PetscCall(PetscFree(obj->fline));
  PetscCall(PetscFree(obj->fgroup));
  for (PetscInt g = 0; g < obj->ngroups; g++) PetscCall(PetscFree(obj->groups[g]));
  PetscCall(PetscFree(obj->groups));
  PetscCall(PetscFree(obj->text));
  PetscCall(PetscFree(obj->proj));
  PetscCall(PetscFree(obj->perm));
  PetscCall(PetscFree(obj->used));
  PetscCall(PetscFree(obj->edges));
  PetscCall(PetscFree(obj->pairs));
  PetscFunctionReturn(0);
}

/* The mesh of the file obj names; whatever it stops at, what it allocated is in obj or in mesh */
static PetscErrorCode MeshFromFile(Cloth cloth, ObjFile *obj, ClothMesh *mesh)
{
  PetscReal rtol = cloth->shape.merge_tolerance;
  PetscInt  nlines, nq = 0;

  PetscFunctionBegin;
  PetscCall(Parse(obj, &nlines));
  PetscCheck(obj->nv || obj->nf, obj->comm, PETSC_ERR_FILE_UNEXPECTED,
             "-hc_mesh %s: the mesh file is empty (%" PetscInt_FMT " lines, no vertices and no faces)", obj->path, nlines);
  PetscCheck(obj->nf, obj->comm, PETSC_ERR_FILE_UNEXPECTED, "-hc_mesh %s: the mesh file has no faces (%" PetscInt_FMT " lines, %" PetscInt_FMT " vertices)",
             obj->path, nlines, obj->nv);
  PetscCall(CheckFaces(obj));
  PetscCall(CheckVertices(obj, rtol));
  PetscCall(BuildSprings(obj, mesh));

  mesh->np = obj->nv;
  PetscCall(PetscMalloc3(3 * mesh->np, &mesh->X, mesh->np, &mesh->mass, mesh->np, &mesh->pinned));
  for (PetscInt p = 0; p < mesh->np; p++) {
    for (PetscInt k = 0; k < 3; k++) mesh->X[3 * p + k] = obj->X[3 * p + k];
    mesh->mass[p]   = 0;
    mesh->pinned[p] = PETSC_FALSE;
  }
  for (PetscInt f = 0; f < obj->nf; f++) {
    const PetscInt  n     = FaceSize(obj, f);
    const PetscReal share = FaceArea(obj, f) / n;

    for (PetscInt k = 0; k < n; k++) mesh->mass[obj->corner[4 * f + k]] += share;
    nq += n == 4;
  }
  for (PetscInt p = 0; p < mesh->np; p++) mesh->mass[p] = cloth->shape.particle_mass > 0 ? cloth->shape.particle_mass : cloth->shape.density * mesh->mass[p];

  /* display faces: one size for the output file, so a mesh with any triangle is all triangles */
  mesh->face_size = nq == obj->nf ? 4 : 3;
  mesh->nfaces    = mesh->face_size == 4 ? obj->nf : obj->nf + nq;
  PetscCall(PetscMalloc2(mesh->face_size * mesh->nfaces, &mesh->faces, mesh->nfaces, &mesh->face_group));
  for (PetscInt f = 0, m = 0, d = 0; f < obj->nf; f++) {
    const PetscInt *c = &obj->corner[4 * f];

    if (mesh->face_size == 4 || FaceSize(obj, f) == 3) {
      for (PetscInt k = 0; k < mesh->face_size; k++) mesh->faces[m++] = c[k];
      mesh->face_group[d++] = obj->fgroup[f];
    } else {
      const PetscInt split[6] = {c[0], c[1], c[2], c[0], c[2], c[3]};

      for (PetscInt k = 0; k < 6; k++) mesh->faces[m++] = split[k];
      mesh->face_group[d++] = obj->fgroup[f];
      mesh->face_group[d++] = obj->fgroup[f];
    }
  }
  /* the whole mesh, on every rank (ClothMeshKeepBlock cuts it) */
  mesh->np_global     = mesh->np;
  mesh->ns_global     = mesh->ns;
  mesh->nfaces_global = mesh->nfaces;
  mesh->p0 = mesh->s0 = mesh->f0 = 0;
  mesh->ngroups                  = obj->ngroups;
  mesh->groups                   = obj->groups; /* the mesh keeps the names */
  obj->groups                    = NULL;
  obj->ngroups                   = 0;
  PetscFunctionReturn(0);
}

/*
  ClothMeshCreateOBJ - the mesh of a Wavefront OBJ file (-hc_mesh): particles, masses, springs
  by family, display faces; no pins (ClothMeshApplyPins adds -hc_pin_indices). Collective: every
  rank reads the file.
*/
PetscErrorCode ClothMeshCreateOBJ(Cloth cloth, const char path[], ClothMesh *mesh)
{
  MPI_Comm          comm = PetscObjectComm((PetscObject)cloth);
  ObjFile           obj  = {0};
  PetscBool         set;
  PetscErrorCode    ierr;
  const char *const grid[] = {"-hc_nx", "-hc_ny", "-hc_width", "-hc_height", "-hc_orientation", "-hc_origin"};

  PetscFunctionBegin;
  PetscCheck(!cloth->shape.user_mesh, comm, PETSC_ERR_ARG_WRONGSTATE, "-hc_mesh %s: the cloth already has particles from ClothSetParticles; give one mesh",
             path);
  /* given, but the mesh file sets what they would: say so rather than ignore them silently */
  for (size_t k = 0; k < PETSC_STATIC_ARRAY_LENGTH(grid); k++) {
    PetscCall(PetscOptionsHasName(((PetscObject)cloth)->options, ((PetscObject)cloth)->prefix, grid[k], &set));
    if (set) PetscCall(PetscPrintf(comm, "WARNING: %s does not apply with -hc_mesh %s: the mesh file gives the particles\n", grid[k], path));
  }
  obj.path    = path;
  obj.comm    = comm;
  obj.current = -1;
  ierr        = MeshFromFile(cloth, &obj, mesh);
  PetscCall(ObjFileDestroy(&obj)); /* a rejected file leaves nothing allocated */
  PetscCall(ierr);
  PetscFunctionReturn(0);
}
