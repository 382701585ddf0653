static char help[] = "Spring counts of the grid against the paper's formulas, on any number of ranks.\n";
#include <hycloth.h>

int main(int argc, char **argv)
{
  const PetscInt sizes[][2] = {
    {32, 32},
    {16, 12},
    {7,  5 },
    {2,  2 }
  };

  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  for (size_t t = 0; t < PETSC_STATIC_ARRAY_LENGTH(sizes); t++) {
    const PetscInt nx = sizes[t][0], ny = sizes[t][1];
    const PetscInt expect[3] = {(nx - 1) * ny + nx * (ny - 1), 2 * (nx - 1) * (ny - 1), (nx - 2) * ny + nx * (ny - 2)};
    Cloth          cloth;
    PetscInt       np, counts[CLOTH_NUM_FAMILIES];
    char           v[16];

    PetscCall(PetscSNPrintf(v, sizeof(v), "%" PetscInt_FMT, nx));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_nx", v));
    PetscCall(PetscSNPrintf(v, sizeof(v), "%" PetscInt_FMT, ny));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_ny", v));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_output", "none"));
    PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
    PetscCall(ClothSetFromOptions(cloth));
    PetscCall(ClothSetUp(cloth));
    PetscCall(ClothGetCounts(cloth, &np, counts));
    PetscCheck(np == nx * ny, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%" PetscInt_FMT "x%" PetscInt_FMT ": %" PetscInt_FMT " particles", nx, ny, np);
    for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++)
      PetscCheck(counts[f] == expect[f], PETSC_COMM_WORLD, PETSC_ERR_PLIB,
                 "%" PetscInt_FMT "x%" PetscInt_FMT ": %" PetscInt_FMT " %s springs, formula %" PetscInt_FMT, nx, ny, counts[f], ClothSpringFamilies[f],
                 expect[f]);
    if (nx == 32 && ny == 32)
      PetscCheck(counts[0] + counts[1] + counts[2] == 5826, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "32x32 must have the paper's 5826 springs");
    if (nx == 16 && ny == 12)
      PetscCheck(counts[0] + counts[1] + counts[2] == 1014, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "16x12 must have the paper's 1014 springs");
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "%" PetscInt_FMT "x%" PetscInt_FMT ": structural %" PetscInt_FMT " shear %" PetscInt_FMT " bending %" PetscInt_FMT "\n", nx, ny,
                          counts[0], counts[1], counts[2]));
    PetscCall(ClothDestroy(&cloth));
  }
  PetscCall(PetscFinalize());
  return 0;
}
