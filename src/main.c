static char help[] = "hycloth: mass-spring cloth with the locally adaptive hybrid explicit/implicit integration.\n"
                     "A scene is a YAML file of options: hycloth -options_file_yaml meshes/scene.yaml [-hc_... overrides]\n\n";

#include <hycloth.h>

int main(int argc, char **argv)
{
  Cloth cloth;

  /* MPI first, so that a broken scene file is reported once and every rank exits cleanly */
  MPI_Init(&argc, &argv);
  if (ClothCheckSceneFiles(MPI_COMM_WORLD, argc, argv)) {
    MPI_Finalize();
    return 1;
  }
  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  PetscCall(ClothSetFromOptions(cloth));
  PetscCall(ClothSetUp(cloth));
  PetscCall(ClothCheckSceneKeys(cloth, argc, argv));
  PetscCall(ClothRun(cloth));
  PetscCall(ClothDestroy(&cloth));
  PetscCall(PetscFinalize());
  MPI_Finalize(); /* PETSc leaves MPI to whoever started it */
  return 0;
}
