/* A plane collider (the ground, or an incline): particles stay on the side its normal points to */
#include "collider.h"

typedef struct {
  PetscReal            point[3], n[3];
  ClothColliderSurface contact;
} Plane;

static void Clearance_Plane(ClothEffect e, const PetscReal x[3], PetscReal *d, PetscReal n[3])
{
  const Plane *plane = (Plane *)e->ctx;

  *d = (x[0] - plane->point[0]) * plane->n[0] + (x[1] - plane->point[1]) * plane->n[1] + (x[2] - plane->point[2]) * plane->n[2] - plane->contact.thickness;
  for (PetscInt k = 0; k < 3; k++) n[k] = plane->n[k];
}

static PetscErrorCode Shape_Plane(ClothEffect e, ClothShape *shape)
{
  const Plane *plane = (Plane *)e->ctx;

  PetscFunctionBegin;
  shape->type     = "plane";
  shape->n        = 2;
  shape->names[0] = "point";
  shape->lens[0]  = 3;
  shape->names[1] = "normal";
  shape->lens[1]  = 3;
  for (PetscInt k = 0; k < 3; k++) {
    shape->values[0][k] = plane->point[k];
    shape->values[1][k] = plane->n[k];
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Plane(Cloth cloth, ClothEffect e)
{
  MPI_Comm  comm = PetscObjectComm((PetscObject)cloth);
  Plane    *plane;
  PetscReal len;

  PetscFunctionBegin;
  PetscCall(PetscNew(&plane));
  e->ctx          = plane; /* ClothEffectsDestroy frees it, whatever fails below */
  plane->point[2] = -1.5;
  plane->n[2]     = 1;
  PetscOptionsBegin(comm, ((PetscObject)cloth)->prefix, "Plane collider", "Cloth");
  PetscCall(ClothOptionsVec3(PetscOptionsObject, comm, "-hc_plane_point", "A point of the plane x,y,z (m)", "x,y,z", plane->point, NULL));
  PetscCall(ClothOptionsVec3(PetscOptionsObject, comm, "-hc_plane_normal", "The plane's normal nx,ny,nz, towards the side particles stay on", "nx,ny,nz",
                             plane->n, NULL));
  PetscCall(ClothColliderOptions(PetscOptionsObject, cloth, "plane", &plane->contact));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)cloth)));
  len = PetscSqrtReal(plane->n[0] * plane->n[0] + plane->n[1] * plane->n[1] + plane->n[2] * plane->n[2]);
  PetscCheck(len > 0 && !PetscIsInfOrNanReal(len), comm, PETSC_ERR_USER_INPUT, "-hc_plane_normal must be a finite, non-zero vector");
  for (PetscInt k = 0; k < 3; k++) plane->n[k] /= len;
  e->clearance = Clearance_Plane;
  e->friction  = plane->contact.friction;
  e->thickness = plane->contact.thickness;
  e->shape     = Shape_Plane;
  PetscFunctionReturn(0);
}
