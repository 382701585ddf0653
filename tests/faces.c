static char help[] = "ClothSetFaces: a mesh from arrays moves exactly as the same mesh read from an OBJ file, on any number of ranks,\n"
                     "and bad arrays or bad faces stop with a message that names the face or the vertex.\n";
#include <hycloth.h>
#include <math.h>
#include <string.h>

#define N 6 /* the sheet is N x N vertices, 1 m square in the x-z plane */

/* Its vertices, and faces: quads in the top half, each lower quad split in two triangles */
static void Sheet(PetscReal X[3 * N * N], PetscInt corners[4 * 2 * (N - 1) * (N - 1)], PetscInt *nf)
{
  *nf = 0;
  for (PetscInt j = 0; j < N; j++)
    for (PetscInt i = 0; i < N; i++) {
      X[3 * (j * N + i)]     = i / (PetscReal)(N - 1);
      X[3 * (j * N + i) + 1] = 0.1 * i * j / (PetscReal)((N - 1) * (N - 1)); /* not flat */
      X[3 * (j * N + i) + 2] = -j / (PetscReal)(N - 1);
    }
  for (PetscInt j = 0; j < N - 1; j++)
    for (PetscInt i = 0; i < N - 1; i++) {
      const PetscInt a = j * N + i, b = a + 1, c = a + N + 1, d = a + N;
      PetscInt      *f = &corners[4 * *nf];

      if (j < (N - 1) / 2) {
        f[0] = a, f[1] = b, f[2] = c, f[3] = d;
        (*nf)++;
      } else {
        f[0] = a, f[1] = b, f[2] = c, f[3] = -1;
        f[4] = a, f[5] = c, f[6] = d, f[7] = -1;
        *nf += 2;
      }
    }
}

/* The same mesh as an OBJ file, written by rank 0 with coordinates that read back exactly */
static PetscErrorCode WriteObj(const char path[], PetscInt nv, const PetscReal X[], PetscInt nf, const PetscInt corners[])
{
  PetscMPIInt rank;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  if (!rank) {
    FILE *fp = fopen(path, "w");

    PetscCheck(fp, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "Cannot write %s", path);
    for (PetscInt p = 0; p < nv; p++) fprintf(fp, "v %.17g %.17g %.17g\n", (double)X[3 * p], (double)X[3 * p + 1], (double)X[3 * p + 2]);
    for (PetscInt f = 0; f < nf; f++) {
      fprintf(fp, "f");
      for (PetscInt k = 0; k < 4 && corners[4 * f + k] >= 0; k++) fprintf(fp, " %d", (int)corners[4 * f + k] + 1);
      fprintf(fp, "\n");
    }
    PetscCheck(!fclose(fp), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "Cannot write %s", path);
  }
  PetscCallMPI(MPI_Barrier(PETSC_COMM_WORLD));
  PetscFunctionReturn(0);
}

/* A cloth of the arrays (mesh NULL) or of the file, run 30 steps: its counts and final positions in input order */
static PetscErrorCode Run(const char mesh[], PetscInt nv, const PetscReal X[], PetscInt nf, const PetscInt corners[], PetscInt counts[3], Vec *x)
{
  Cloth          cloth;
  const PetscInt pins[] = {0, N - 1};
  PetscInt       np;

  PetscFunctionBegin;
  if (mesh) PetscCall(PetscOptionsSetValue(NULL, "-hc_mesh", mesh));
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  if (!mesh) PetscCall(ClothSetFaces(cloth, nv, X, nf, corners));
  PetscCall(ClothSetPinned(cloth, 2, pins));
  PetscCall(ClothSetFromOptions(cloth));
  PetscCall(ClothSetUp(cloth));
  PetscCall(ClothGetCounts(cloth, &np, counts));
  PetscCheck(np == nv, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s: %" PetscInt_FMT " particles, not %" PetscInt_FMT, mesh ? mesh : "ClothSetFaces", np, nv);
  for (PetscInt s = 0; s < 30; s++) PetscCall(ClothStep(cloth));
  PetscCall(ClothGetNaturalPositions(cloth, x));
  PetscCall(ClothDestroy(&cloth));
  if (mesh) PetscCall(PetscOptionsClearValue(NULL, "-hc_mesh"));
  PetscFunctionReturn(0);
}

/* The arrays against the file: the same springs, and the same motion (one pipeline, in one order: to round-off) */
static PetscErrorCode TestSameAsObj(void)
{
  PetscReal   X[3 * N * N], diff, moved;
  PetscInt    corners[4 * 2 * (N - 1) * (N - 1)], nf, a[3], b[3];
  PetscMPIInt size;
  char        path[64];
  Vec         xa, xb, x0;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(PETSC_COMM_WORLD, &size));
  PetscCall(PetscSNPrintf(path, sizeof(path), "faces_np%d.obj", (int)size)); /* the 1- and 2-rank runs may run at once */
  Sheet(X, corners, &nf);
  PetscCall(WriteObj(path, N * N, X, nf, corners));
  PetscCall(Run(NULL, N * N, X, nf, corners, a, &xa));
  PetscCall(Run(path, N * N, X, nf, corners, b, &xb));
  for (PetscInt f = 0; f < 3; f++)
    PetscCheck(a[f] == b[f] && a[f] > 0, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s springs: %" PetscInt_FMT " from the arrays, %" PetscInt_FMT " from %s",
               ClothSpringFamilies[f], a[f], b[f], path);
  PetscCall(VecDuplicate(xa, &x0));
  {
    PetscInt     lo, hi;
    PetscScalar *v;

    PetscCall(VecGetOwnershipRange(x0, &lo, &hi));
    PetscCall(VecGetArray(x0, &v));
    for (PetscInt i = lo; i < hi; i++) v[i - lo] = X[i];
    PetscCall(VecRestoreArray(x0, &v));
  }
  PetscCall(VecAXPY(x0, -1.0, xa));
  PetscCall(VecNorm(x0, NORM_INFINITY, &moved));
  PetscCall(VecAXPY(xb, -1.0, xa));
  PetscCall(VecNorm(xb, NORM_INFINITY, &diff));
  PetscCheck(moved > 1e-3, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "The sheet did not fall (moved %g)", (double)moved);
  PetscCheck(diff <= 1e-12, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "The arrays and %s end %g apart", path, (double)diff);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "same as %s: springs %" PetscInt_FMT " %" PetscInt_FMT " %" PetscInt_FMT ", moved %g, apart %g\n", path, a[0], a[1],
                        a[2], (double)moved, (double)diff));
  PetscCall(VecDestroy(&x0));
  PetscCall(VecDestroy(&xa));
  PetscCall(VecDestroy(&xb));
  PetscFunctionReturn(0);
}

/* PETSc's message of the error ierr must contain want */
static PetscErrorCode ExpectMessage(PetscErrorCode ierr, const char want[], const char what[])
{
  const char *text     = NULL;
  char       *specific = NULL;

  PetscFunctionBegin;
  PetscCheck(ierr, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s: no error", what);
  PetscCall(PetscErrorMessage(ierr, &text, &specific));
  PetscCheck(specific && strstr(specific, want), PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s: the message '%s' does not say '%s'", what,
             specific ? specific : "(none)", want);
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%s: %s\n", what, specific));
  PetscFunctionReturn(0);
}

/* A bad mesh: ClothSetFaces (at_call) or ClothSetUp must stop with a message that says want */
static PetscErrorCode ExpectRejected(const char what[], PetscInt nv, const PetscReal X[], PetscInt nf, const PetscInt corners[], PetscBool at_call,
                                     const char want[])
{
  Cloth          cloth;
  PetscErrorCode ierr;

  PetscFunctionBegin;
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ClothSetFaces(cloth, nv, X, nf, corners);
  if (!ierr && !at_call) {
    ierr = ClothSetFromOptions(cloth);
    if (!ierr) ierr = ClothSetUp(cloth);
  }
  PetscCall(PetscPopErrorHandler());
  PetscCall(ExpectMessage(ierr, want, what));
  PetscCall(ClothDestroy(&cloth));
  PetscFunctionReturn(0);
}

static PetscErrorCode TestRejected(void)
{
  /* a unit square's corners and a fifth vertex above its edge 0-1 */
  const PetscReal X[]         = {0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, -1, 0.5, 1, 0};
  const PetscReal nan_X[]     = {0, 0, 0, 1, 0, 0, 1, 0, -1, 0, NAN, -1};
  const PetscReal line_X[]    = {0, 0, 0, 1, 0, 0, 2, 0, 0};
  const PetscReal twin_X[]    = {0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, 0};
  const PetscInt  quad[]      = {0, 1, 2, 3};
  const PetscInt  two[]       = {0, 1, 2, -1, 0, 2, 3, -1};
  const PetscInt  far[]       = {0, 1, 2, -1, 0, 2, 7, -1};
  const PetscInt  fourth[]    = {0, 1, 2, -2};
  const PetscInt  repeated[]  = {0, 1, 2, -1, 0, 3, 3, -1};
  const PetscInt  collinear[] = {0, 1, 2, -1};
  const PetscInt  fan[]       = {0, 1, 2, -1, 0, 1, 3, -1, 1, 0, 4, -1}; /* edge 0-1 in three faces */
  const PetscInt  twice[]     = {0, 1, 2, -1, 2, 1, 0, -1};
  const PetscInt  twins[]     = {0, 1, 2, -1, 3, 1, 2, -1};
  Cloth           cloth;
  PetscErrorCode  ierr;

  PetscFunctionBegin;
  /* the arrays, at the call */
  PetscCall(ExpectRejected("corner past the vertices", 4, X, 2, far, PETSC_TRUE, "ClothSetFaces: face 1: corner 2 is 7, not a vertex (0 to 3)"));
  PetscCall(ExpectRejected("fourth corner below -1", 4, X, 1, fourth, PETSC_TRUE,
                           "ClothSetFaces: face 0: corner 3 is -2, not a vertex (0 to 3, or -1 for a triangle)"));
  PetscCall(ExpectRejected("non-finite coordinate", 4, nan_X, 1, quad, PETSC_TRUE, "ClothSetFaces: vertex 3 has a non-finite coordinate"));
  PetscCall(ExpectRejected("no faces", 4, X, 0, quad, PETSC_TRUE, "ClothSetFaces: need 1 to"));
  /* the mesh, at the set-up: the checks of a mesh file, in the arrays' words */
  PetscCall(ExpectRejected("repeated vertex", 4, X, 2, repeated, PETSC_FALSE, "ClothSetFaces: face 1: degenerate face: vertex 3 appears twice"));
  PetscCall(ExpectRejected("no area", 3, line_X, 1, collinear, PETSC_FALSE, "ClothSetFaces: face 0: degenerate face of vertices 0 1 2: no area"));
  PetscCall(ExpectRejected("non-manifold edge", 5, X, 3, fan, PETSC_FALSE,
                           "ClothSetFaces: face 2: the edge between vertices 0 and 1 is in 3 faces (faces 0, 1, 2): non-manifold edges are rejected"));
  PetscCall(
    ExpectRejected("face given twice", 3, X, 2, twice, PETSC_FALSE, "ClothSetFaces: face 1: this face has the same vertices as face 0: a face given twice"));
  PetscCall(
    ExpectRejected("duplicate vertices", 4, twin_X, 2, twins, PETSC_FALSE, "ClothSetFaces: vertex 3 is 0. from vertex 0, within -hc_mesh_merge_tolerance"));
  PetscCall(ExpectRejected("unused vertex", 5, X, 2, two, PETSC_FALSE, "ClothSetFaces: vertex 4 is in no face"));

  /* one mesh only: not with ClothSetParticles, nor with -hc_mesh */
  {
    const PetscReal mass[] = {1, 1, 1, 1};

    PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
    PetscCall(ClothSetParticles(cloth, 4, X, mass));
    PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
    ierr = ClothSetFaces(cloth, 4, X, 1, quad);
    PetscCall(PetscPopErrorHandler());
    PetscCall(ExpectMessage(ierr, "ClothSetFaces: the cloth already has particles from ClothSetParticles", "after ClothSetParticles"));
    PetscCall(ClothDestroy(&cloth));
  }
  PetscCall(PetscOptionsSetValue(NULL, "-hc_mesh", "some.obj"));
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  PetscCall(ClothSetFaces(cloth, 4, X, 1, quad));
  PetscCall(PetscPushErrorHandler(PetscReturnErrorHandler, NULL));
  ierr = ClothSetFromOptions(cloth);
  if (!ierr) ierr = ClothSetUp(cloth);
  PetscCall(PetscPopErrorHandler());
  PetscCall(ExpectMessage(ierr, "-hc_mesh some.obj: the cloth already has faces from ClothSetFaces; give one mesh", "with -hc_mesh"));
  PetscCall(ClothDestroy(&cloth));
  PetscCall(PetscOptionsClearValue(NULL, "-hc_mesh"));
  PetscFunctionReturn(0);
}

int main(int argc, char **argv)
{
  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(PetscOptionsSetValue(NULL, "-hc_output", "none"));
  PetscCall(PetscOptionsSetValue(NULL, "-ksp_rtol", "1e-12"));
  PetscCall(PetscOptionsSetValue(NULL, "-hc_dt", "0.005"));
  PetscCall(TestSameAsObj());
  PetscCall(TestRejected());
  PetscCall(PetscFinalize());
  return 0;
}
