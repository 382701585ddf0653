/* The model: mesh sources (the grid, OBJ and Gmsh files, ClothSetFaces), the spring laws, the materials of regions, and the
   scene files' keys */
#ifndef CLOTH_MODEL_H
#define CLOTH_MODEL_H

#include "clothimpl.h"

/* materials per region (material.c) */
PETSC_INTERN PetscErrorCode ClothRegionsSetFromOptions(PetscOptionItems *, Cloth);
PETSC_INTERN PetscErrorCode ClothMeshApplyRegions(Cloth, ClothMesh *);

/* a rank's block of the mesh (block.c) */
PETSC_INTERN PetscErrorCode ClothMeshBlock(MPI_Comm, PetscInt, PetscInt *, PetscInt *);
PETSC_INTERN PetscErrorCode ClothMeshKeepBlock(Cloth, ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshCheckMasses(Cloth, const ClothMesh *);

/* mesh sources (grid.c; obj.c: OBJ and Gmsh files, ClothSetFaces' arrays), and where -hc_mesh's file is (mesh_path.c) */
PETSC_INTERN PetscErrorCode ClothMeshCreateGrid(Cloth, ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshCreateOBJ(Cloth, const char[], ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshFindFile(Cloth, char[], size_t);
PETSC_INTERN PetscErrorCode ClothMeshDestroy(ClothMesh *);
PETSC_INTERN PetscErrorCode ClothMeshApplyPins(Cloth, ClothMesh *);

/* the laws of one spring (springs.c) */
PETSC_INTERN void      ClothSpringEval(const PetscReal[3], const PetscReal[3], const PetscReal[3], const PetscReal[3], PetscReal, ClothSpringFamily,
                                       const ClothSpringMaterial *, PetscReal[3], PetscReal[9], PetscReal[9]);
PETSC_INTERN PetscReal ClothSpringEnergy(const PetscReal[3], const PetscReal[3], PetscReal, ClothSpringFamily, const ClothSpringMaterial *);
PETSC_INTERN PetscReal ClothSpringTangentStiffness(const PetscReal[3], const PetscReal[3], PetscReal, ClothSpringFamily, const ClothSpringMaterial *);
PETSC_INTERN PetscBool ClothSpringCompressionAhead(const PetscReal[3], const PetscReal[3], const PetscReal[3], const PetscReal[3], PetscReal, PetscReal,
                                                   const ClothSpringMaterial *, PetscReal[9]);

#endif
