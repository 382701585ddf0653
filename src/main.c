static char help[] = "hycloth: mass-spring cloth with the locally adaptive hybrid explicit/implicit integration.\n"
                     "A scene is a YAML file of options: hycloth -options_file_yaml meshes/scene.yaml [-hc_... overrides]\n\n";

#include <hycloth.h>

int main(int argc, char **argv)
{
  Cloth cloth;

  if (ClothCheckSceneFiles(argc, argv)) return 1;
  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
  PetscCall(ClothSetFromOptions(cloth));
  PetscCall(ClothSetUp(cloth));
  PetscCall(ClothRun(cloth));
  PetscCall(ClothDestroy(&cloth));
  PetscCall(PetscFinalize());
  return 0;
}
