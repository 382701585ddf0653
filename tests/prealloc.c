static char help[] = "The implicit matrix is preallocated exactly: no malloc during assembly, for aij, baij and sbaij.\n";
/* Steps a 16x16 implicit cloth with each matrix type; after every step the matrix must report no
   mallocs (MatGetInfo) and as many nonzeros as allocated, and all types must give the same state. */
#include <hycloth.h>

int main(int argc, char **argv)
{
  const char *types[] = {"aij", "baij", "sbaij"};
  PetscReal   norms[3];

  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  for (int t = 0; t < 3; t++) {
    Cloth cloth;
    Vec   X;

    PetscCall(PetscOptionsSetValue(NULL, "-mat_type", types[t]));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_nx", "16"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_ny", "16"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_integrator", "implicit"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_output", "none"));
    PetscCall(PetscOptionsSetValue(NULL, "-ksp_rtol", "1e-12"));
    PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
    PetscCall(ClothSetFromOptions(cloth));
    PetscCall(ClothSetUp(cloth));
    for (int s = 0; s < 20; s++) {
      Mat     A;
      MatInfo info;

      PetscCall(ClothStep(cloth));
      PetscCall(ClothGetMatrix(cloth, &A));
      PetscCall(MatGetInfo(A, MAT_GLOBAL_SUM, &info));
      PetscCheck(info.mallocs == 0, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s: %g mallocs during assembly at step %d", types[t], info.mallocs, s + 1);
      /* a matrix made from the pattern's own arrays (src/system/aijfill.c, AIJ on 1 rank) has nothing
         allocated beyond them, and PETSc does not count them as allocated (nz_allocated 0) */
      PetscCheck(info.nz_unneeded == 0 || (info.nz_allocated == 0 && info.nz_used > 0), PETSC_COMM_WORLD, PETSC_ERR_PLIB,
                 "%s: %g preallocated nonzeros unused at step %d", types[t], info.nz_unneeded, s + 1);
    }
    PetscCall(ClothGetPositions(cloth, &X));
    PetscCall(VecNorm(X, NORM_2, &norms[t]));
    PetscCall(ClothRestorePositions(cloth, &X));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-5s: no mallocs in 20 assemblies, |x| = %.12f\n", types[t], (double)norms[t]));
    PetscCall(ClothDestroy(&cloth));
  }
  PetscCheck(PetscAbsReal(norms[1] - norms[0]) < 1e-9 * norms[0] && PetscAbsReal(norms[2] - norms[0]) < 1e-9 * norms[0], PETSC_COMM_WORLD, PETSC_ERR_PLIB,
             "matrix types disagree");
  PetscCall(PetscFinalize());
  return 0;
}
