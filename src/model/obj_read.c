/* Reading an OBJ file in chunks: rank r reads the lines that start in bytes [r L / size,
   (r + 1) L / size) of the file's L, parses them with the file's line and vertex numbers (each
   rank counts its chunk's lines and `v` lines first; the counts before it are a prefix sum), and
   sends the vertices and faces to their blocks. Group names are gathered from every chunk in
   order, and a chunk's faces before its first `g` line take the group the chunks before it left
   current. */
#include "obj_file.h"
#include "parallel/parallel.h"
#include <errno.h>

#define WHITESPACE " \t\r\v\f"

/* the group of faces before a chunk's first `g` line: the previous chunk's (resolved later) */
#define INHERITED (-2)

/* What a rank parses of its chunk: local numbering, file line numbers */
typedef struct {
  PetscInt   line0, vbase; /* the file's lines and vertices before the chunk */
  PetscInt   nv, maxv, nf, maxf;
  PetscReal *X;
  PetscInt  *vline, *corner, *fline, *fgroup;
  char     **groups; /* this chunk's group names, in order of first appearance */
  PetscInt   ngroups, maxgroups, current;
  PetscInt   last; /* the group current at the chunk's end: INHERITED if it has no `g` line */
} Chunk;

static PetscErrorCode ChunkDestroy(Chunk *c)
{
  PetscFunctionBegin;
  PetscCall(PetscFree(c->X));
  PetscCall(PetscFree(c->vline));
  PetscCall(PetscFree(c->corner));
  PetscCall(PetscFree(c->fline));
  PetscCall(PetscFree(c->fgroup));
  for (PetscInt g = 0; g < c->ngroups; g++) PetscCall(PetscFree(c->groups[g]));
  PetscCall(PetscFree(c->groups));
  PetscFunctionReturn(0);
}

/* This rank's chunk of the file's bytes: from the first line that starts at or after
   rank L / size to the first that starts at or after (rank + 1) L / size */
static PetscErrorCode ReadChunk(ObjFile *obj, char **text, size_t *len)
{
  FILE     *fp   = fopen(obj->path, "rb");
  long long size = 0, start = 0, *starts;
  int       err = 0;
  PetscBool ok  = PETSC_TRUE;

  PetscFunctionBegin;
  *text = NULL;
  *len  = 0;
  if (!fp) PetscCall(ObjFail(obj, 0, 0, PETSC_ERR_FILE_OPEN, "-hc_mesh %s: cannot open the mesh file: %s", obj->path, strerror(errno)));
  {
    /* a rank that opened it hears of those that could not */
    PetscErrorCode ierr = ObjRaise(obj);

    if (ierr && fp) fclose(fp);
    PetscCall(ierr);
  }
  if (fseeko(fp, 0, SEEK_END) || (size = (long long)ftello(fp)) < 0) {
    err = errno;
    ok  = PETSC_FALSE;
  }
  if (ok && obj->rank > 0) {
    const long long at = size * obj->rank / obj->size;
    int             ch = 0;

    /* the first line start at or after `at`: just after the first newline at or after at - 1 */
    if (at > 0 && !fseeko(fp, (off_t)(at - 1), SEEK_SET)) {
      for (start = at - 1; (ch = fgetc(fp)) != EOF && ch != '\n'; start++) { }
      start = ch == EOF ? size : start + 1;
    }
    if (ferror(fp)) {
      err = errno;
      ok  = PETSC_FALSE;
    }
  }
  PetscCall(PetscMalloc1(obj->size + 1, &starts));
  PetscCallMPI(MPI_Allgather(&start, 1, MPI_LONG_LONG, starts, 1, MPI_LONG_LONG, obj->comm));
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, &size, 1, MPI_LONG_LONG, MPI_MAX, obj->comm));
  starts[obj->size] = size;
  if (ok) {
    /* a line longer than a chunk: the later chunk starts where the earlier one's line ends */
    const long long end = PetscMax(starts[obj->rank], starts[obj->rank + 1]);

    *len = (size_t)(end - starts[obj->rank]);
    PetscCall(PetscMalloc1(*len + 1, text));
    if (*len && (fseeko(fp, (off_t)starts[obj->rank], SEEK_SET) || fread(*text, 1, *len, fp) != *len)) {
      err = ferror(fp) ? errno : EIO;
      ok  = PETSC_FALSE;
    }
    (*text)[*len] = 0;
  }
  PetscCall(PetscFree(starts));
  fclose(fp);
  if (!ok) PetscCall(ObjFail(obj, 0, 0, PETSC_ERR_FILE_READ, "-hc_mesh %s: cannot read the mesh file: %s", obj->path, strerror(err)));
  PetscCall(ObjRaise(obj));
  PetscFunctionReturn(0);
}

/* The keyword of a line (its first word, comments aside) at *key, its length in *n; 0 for none */
static void Keyword(const char *line, size_t length, const char **key, size_t *n)
{
  size_t i = 0, j;

  while (i < length && strchr(WHITESPACE, line[i]) && line[i]) i++;
  for (j = i; j < length && line[j] && line[j] != '#' && !strchr(WHITESPACE, line[j]); j++) { }
  *key = line + i;
  *n   = j - i;
}

/* The chunk's lines and `v` lines, for the numbers of the chunks after it */
static void Count(const char *text, size_t len, PetscInt *nlines, PetscInt *nv)
{
  *nlines = *nv = 0;
  for (const char *line = text, *next; line < text + len; line = next) {
    const char *end = (const char *)memchr(line, '\n', (size_t)(text + len - line)), *key;
    size_t      n;

    next = end ? end + 1 : text + len;
    (*nlines)++;
    Keyword(line, (size_t)((end ? end : next) - line), &key, &n);
    if (n == 1 && key[0] == 'v') (*nv)++;
  }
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
   checked once the whole file is read); a negative one counts back from the last vertex read.
   *vertex < 0 when the corner is refused (the error is recorded). */
static PetscErrorCode ParseCorner(ObjFile *obj, Chunk *c, PetscInt line, const char *tok, PetscInt *vertex)
{
  const PetscInt so_far = c->vbase + c->nv;
  const char    *s;
  PetscInt       i, t;
  PetscBool      ok;

  PetscFunctionBegin;
  *vertex = -1;
  ok      = ParseInteger(tok, &i, &s);
  if (ok && *s == '/') {
    s++;
    if (*s != '/') ok = ParseInteger(s, &t, &s);
    if (ok && *s == '/') ok = ParseInteger(s + 1, &t, &s);
  }
  if (!ok || *s) {
    PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "face corner '%s' is not a vertex reference (i, i/t, i//n or i/t/n)", obj->path, line, tok));
  } else if (i == 0) {
    PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "vertex index 0 in face corner '%s': OBJ indices start at 1", obj->path, line, tok));
  } else if (i > 0) *vertex = i - 1;
  else if (so_far + i < 0) {
    PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED,
                      AT "relative vertex index %" PetscInt_FMT " points before the first vertex (%" PetscInt_FMT " vertices so far)", obj->path, line, i,
                      so_far));
  } else *vertex = so_far + i;
  PetscFunctionReturn(0);
}

static PetscErrorCode ParseVertex(ObjFile *obj, Chunk *c, PetscInt line, char **save)
{
  PetscReal x[6];
  PetscInt  n = 0;

  PetscFunctionBegin;
  for (char *tok; (tok = strtok_r(NULL, WHITESPACE, save)); n++) {
    char *end;

    if (n >= 6) {
      PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "a vertex takes x y z, x y z w or x y z r g b: more than 6 values", obj->path, line));
      PetscFunctionReturn(0);
    }
    x[n] = strtod(tok, &end);
    if (end == tok || *end) {
      PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "vertex coordinate '%s' is not a number", obj->path, line, tok));
      PetscFunctionReturn(0);
    }
    if (n < 3 && PetscIsInfOrNanReal(x[n])) {
      PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "vertex coordinate '%s' is not finite", obj->path, line, tok));
      PetscFunctionReturn(0);
    }
  }
  if (n != 3 && n != 4 && n != 6) {
    PetscCall(
      ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "a vertex takes x y z, x y z w or x y z r g b, not %" PetscInt_FMT " values", obj->path, line, n));
    PetscFunctionReturn(0);
  }
  if (c->nv == c->maxv) {
    c->maxv = PetscMax(1024, 2 * c->maxv);
    PetscCall(PetscRealloc(3 * c->maxv * sizeof(PetscReal), &c->X));
    PetscCall(PetscRealloc(c->maxv * sizeof(PetscInt), &c->vline));
  }
  for (PetscInt k = 0; k < 3; k++) c->X[3 * c->nv + k] = x[k];
  c->vline[c->nv++] = line;
  PetscFunctionReturn(0);
}

static PetscErrorCode ParseFace(ObjFile *obj, Chunk *c, PetscInt line, char **save)
{
  PetscInt v[4] = {-1, -1, -1, -1}, n = 0;

  PetscFunctionBegin;
  /* count every corner first, so that a polygon's message says how many it has */
  for (char *tok; (tok = strtok_r(NULL, WHITESPACE, save)); n++)
    if (n < 4) {
      PetscCall(ParseCorner(obj, c, line, tok, &v[n]));
      if (v[n] < 0) PetscFunctionReturn(0);
    }
  if (n > 4) {
    PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED,
                      AT "a face of %" PetscInt_FMT " vertices: only triangles and quads are supported (split it into them)", obj->path, line, n));
    PetscFunctionReturn(0);
  }
  if (n < 3) {
    PetscCall(ObjFail(obj, line, 0, PETSC_ERR_FILE_UNEXPECTED, AT "a face needs 3 or 4 vertices, not %" PetscInt_FMT, obj->path, line, n));
    PetscFunctionReturn(0);
  }
  if (c->nf == c->maxf) {
    c->maxf = PetscMax(1024, 2 * c->maxf);
    PetscCall(PetscRealloc(4 * c->maxf * sizeof(PetscInt), &c->corner));
    PetscCall(PetscRealloc(c->maxf * sizeof(PetscInt), &c->fline));
    PetscCall(PetscRealloc(c->maxf * sizeof(PetscInt), &c->fgroup));
  }
  c->fgroup[c->nf] = c->current;
  for (PetscInt k = 0; k < 4; k++) c->corner[4 * c->nf + k] = v[k];
  c->fline[c->nf++] = line;
  PetscFunctionReturn(0);
}

/* `g name ...`: the faces that follow belong to the group of the first name (`g` alone: none);
   regions take their materials by group name (-hc_region<r>_group) */
static PetscErrorCode ParseGroup(Chunk *c, char **save)
{
  const char *name = strtok_r(NULL, WHITESPACE, save);
  PetscInt    g;

  PetscFunctionBegin;
  c->current = c->last = -1;
  if (!name) PetscFunctionReturn(0);
  for (g = 0; g < c->ngroups; g++)
    if (!strcmp(c->groups[g], name)) break;
  if (g == c->ngroups) {
    if (c->ngroups == c->maxgroups) {
      c->maxgroups = PetscMax(8, 2 * c->maxgroups);
      PetscCall(PetscRealloc(c->maxgroups * sizeof(char *), &c->groups));
    }
    PetscCall(PetscStrallocpy(name, &c->groups[c->ngroups++]));
  }
  c->current = c->last = g;
  PetscFunctionReturn(0);
}

/* The chunk's lines, until the first it refuses */
static PetscErrorCode Parse(ObjFile *obj, Chunk *c, char *text, size_t len)
{
  PetscInt lineno = c->line0;

  PetscFunctionBegin;
  for (char *line = text, *next; line < text + len && !ObjFailed(obj); line = next) {
    char     *end = (char *)memchr(line, '\n', (size_t)(text + len - line)), *hash, *key, *save = NULL;
    PetscBool ignored;

    next = end ? end + 1 : text + len;
    if (end) *end = 0;
    lineno++;
    if ((hash = strchr(line, '#'))) *hash = 0;
    if (!(key = strtok_r(line, WHITESPACE, &save))) continue;
    if (!strcmp(key, "v")) PetscCall(ParseVertex(obj, c, lineno, &save));
    else if (!strcmp(key, "f")) PetscCall(ParseFace(obj, c, lineno, &save));
    else if (!strcmp(key, "g")) PetscCall(ParseGroup(c, &save));
    else {
      /* texture coordinates, normals, objects, smoothing and materials: kept for nothing */
      PetscCall(PetscStrInList(key, "vt,vn,o,s,usemtl,mtllib", ',', &ignored));
      if (!ignored)
        PetscCall(ObjFail(obj, lineno, 0, PETSC_ERR_FILE_UNEXPECTED,
                          AT "unknown or unsupported keyword '%s' (this reader knows v, f, vt, vn, g, o, s, usemtl, mtllib)", obj->path, lineno, key));
    }
  }
  PetscFunctionReturn(0);
}

/* The file's group names from every chunk, in order of first appearance, and each face's group
   in that numbering */
static PetscErrorCode MergeGroups(ObjFile *obj, Chunk *c)
{
  PetscMPIInt *lengths, *displ, mine  = 0;
  PetscInt    *map, *lasts, inherited = -1;
  char        *names, *all;

  PetscFunctionBegin;
  for (PetscInt g = 0; g < c->ngroups; g++) mine += (PetscMPIInt)strlen(c->groups[g]) + 1;
  PetscCall(PetscMalloc2(obj->size, &lengths, obj->size + 1, &displ));
  PetscCallMPI(MPI_Allgather(&mine, 1, MPI_INT, lengths, 1, MPI_INT, obj->comm));
  displ[0] = 0;
  for (PetscMPIInt r = 0; r < obj->size; r++) displ[r + 1] = displ[r] + lengths[r];
  PetscCall(PetscMalloc2(mine + 1, &names, displ[obj->size] + 1, &all));
  for (PetscInt g = 0, at = 0; g < c->ngroups; g++) {
    PetscCall(PetscStrcpy(names + at, c->groups[g]));
    at += (PetscInt)strlen(c->groups[g]) + 1;
  }
  PetscCallMPI(MPI_Allgatherv(names, mine, MPI_CHAR, all, lengths, displ, MPI_CHAR, obj->comm));
  PetscCall(PetscMalloc1(c->ngroups + 1, &map));
  /* every rank walks all chunks' names in order: the same table everywhere */
  for (PetscMPIInt r = 0; r < obj->size; r++) {
    for (PetscInt at = displ[r], k = 0; at < displ[r + 1]; at += (PetscInt)strlen(all + at) + 1, k++) {
      PetscInt g;

      for (g = 0; g < obj->ngroups; g++)
        if (!strcmp(obj->groups[g], all + at)) break;
      if (g == obj->ngroups) {
        PetscCall(PetscRealloc((obj->ngroups + 1) * sizeof(char *), &obj->groups));
        PetscCall(PetscStrallocpy(all + at, &obj->groups[obj->ngroups++]));
      }
      if (r == obj->rank) map[k] = g;
    }
  }
  /* the group current where the chunk starts: the last `g` line of the chunks before it */
  PetscCall(PetscMalloc1(obj->size, &lasts));
  {
    const PetscInt last = c->last >= 0 ? map[c->last] : c->last;

    PetscCallMPI(MPI_Allgather(&last, 1, MPIU_INT, lasts, 1, MPIU_INT, obj->comm));
  }
  for (PetscMPIInt r = 0; r < obj->rank; r++)
    if (lasts[r] != INHERITED) inherited = lasts[r];
  for (PetscInt f = 0; f < c->nf; f++) c->fgroup[f] = c->fgroup[f] == INHERITED ? inherited : c->fgroup[f] >= 0 ? map[c->fgroup[f]] : -1;
  PetscCall(PetscFree(lasts));
  PetscCall(PetscFree(map));
  PetscCall(PetscFree2(names, all));
  PetscCall(PetscFree2(lengths, displ));
  PetscFunctionReturn(0);
}

typedef struct {
  PetscReal x[3];
  PetscInt  line;
} VertexItem;

typedef struct {
  PetscInt corner[4], line, group;
} FaceItem;

/* The chunk's vertices and faces to their blocks: chunks and blocks are both in file order, so
   what a block receives comes in order */
static PetscErrorCode ToBlocks(ObjFile *obj, Chunk *c)
{
  PetscMPIInt *dest;
  VertexItem  *vsend, *vrecv;
  FaceItem    *fsend, *frecv;
  PetscInt     n, fbase, nf_global;

  PetscFunctionBegin;
  PetscCallMPI(MPIU_Allreduce(&c->nv, &obj->nv_global, 1, MPIU_INT, MPI_SUM, obj->comm));
  PetscCallMPI(MPI_Scan(&c->nf, &fbase, 1, MPIU_INT, MPI_SUM, obj->comm));
  fbase -= c->nf;
  PetscCallMPI(MPIU_Allreduce(&c->nf, &nf_global, 1, MPIU_INT, MPI_SUM, obj->comm));
  obj->nf_global = nf_global;
  PetscCall(ClothMeshBlock(obj->comm, obj->nv_global, &obj->v0, &obj->nv));
  PetscCall(ClothMeshBlock(obj->comm, obj->nf_global, &obj->f0, &obj->nf));

  PetscCall(PetscMalloc2(c->nv, &vsend, PetscMax(c->nv, c->nf), &dest));
  for (PetscInt k = 0; k < c->nv; k++) {
    for (PetscInt d = 0; d < 3; d++) vsend[k].x[d] = c->X[3 * k + d];
    vsend[k].line = c->vline[k];
    dest[k]       = ClothBlockOwner(obj->nv_global, obj->size, c->vbase + k);
  }
  PetscCall(ClothExchange(obj->comm, c->nv, dest, sizeof(VertexItem), vsend, &n, &vrecv));
  PetscCheck(n == obj->nv, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Block of %" PetscInt_FMT " vertices received %" PetscInt_FMT, obj->nv, n);
  PetscCall(PetscMalloc2(3 * n, &obj->X, n, &obj->vline));
  for (PetscInt k = 0; k < n; k++) {
    for (PetscInt d = 0; d < 3; d++) obj->X[3 * k + d] = vrecv[k].x[d];
    obj->vline[k] = vrecv[k].line;
  }
  PetscCall(PetscFree(vrecv));

  PetscCall(PetscMalloc1(c->nf, &fsend));
  for (PetscInt k = 0; k < c->nf; k++) {
    for (PetscInt d = 0; d < 4; d++) fsend[k].corner[d] = c->corner[4 * k + d];
    fsend[k].line  = c->fline[k];
    fsend[k].group = c->fgroup[k];
    dest[k]        = ClothBlockOwner(obj->nf_global, obj->size, fbase + k);
  }
  PetscCall(ClothExchange(obj->comm, c->nf, dest, sizeof(FaceItem), fsend, &n, &frecv));
  PetscCheck(n == obj->nf, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Block of %" PetscInt_FMT " faces received %" PetscInt_FMT, obj->nf, n);
  PetscCall(PetscMalloc3(4 * n, &obj->corner, n, &obj->fline, n, &obj->fgroup));
  for (PetscInt k = 0; k < n; k++) {
    for (PetscInt d = 0; d < 4; d++) obj->corner[4 * k + d] = frecv[k].corner[d];
    obj->fline[k]  = frecv[k].line;
    obj->fgroup[k] = frecv[k].group;
  }
  PetscCall(PetscFree(frecv));
  PetscCall(PetscFree(fsend));
  PetscCall(PetscFree2(vsend, dest));
  PetscFunctionReturn(0);
}

/* Collective: the file's vertices and faces in blocks, its group names, and its line count; a
   file that cannot be read or has a bad line stops here on every rank */
PetscErrorCode ObjRead(ObjFile *obj)
{
  Chunk          c    = {0};
  char          *text = NULL;
  size_t         len;
  PetscInt       counts[2], before[2];
  PetscErrorCode ierr;

  PetscFunctionBegin;
  PetscCall(ReadChunk(obj, &text, &len));
  Count(text, len, &counts[0], &counts[1]);
  PetscCallMPI(MPI_Scan(counts, before, 2, MPIU_INT, MPI_SUM, obj->comm));
  c.line0   = before[0] - counts[0];
  c.vbase   = before[1] - counts[1];
  c.current = c.last = INHERITED;
  PetscCallMPI(MPIU_Allreduce(&counts[0], &obj->nlines, 1, MPIU_INT, MPI_SUM, obj->comm));
  ierr = Parse(obj, &c, text, len);
  if (!ierr) ierr = PetscFree(text);
  if (!ierr) ierr = ObjRaise(obj);
  if (!ierr) ierr = MergeGroups(obj, &c);
  if (!ierr) ierr = ToBlocks(obj, &c);
  PetscCall(PetscFree(text));
  PetscCall(ChunkDestroy(&c)); /* a refused file leaves nothing of the chunk allocated */
  PetscCall(ierr);
  PetscFunctionReturn(0);
}
