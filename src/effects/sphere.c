/* A sphere collider: particles stay outside it */
#include "collider.h"

typedef struct {
  PetscReal            center[3], radius;
  ClothColliderSurface contact;
} Sphere;

static void Clearance_Sphere(ClothEffect e, const PetscReal x[3], PetscReal *d, PetscReal n[3])
{
  const Sphere   *sphere = (Sphere *)e->ctx;
  const PetscReal r[3]   = {x[0] - sphere->center[0], x[1] - sphere->center[1], x[2] - sphere->center[2]};
  const PetscReal len    = PetscSqrtReal(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);

  *d = len - sphere->radius - sphere->contact.thickness;
  /* at the very centre any direction will do: up */
  for (PetscInt k = 0; k < 3; k++) n[k] = len > 0 ? r[k] / len : (k == 2);
}

static PetscErrorCode Shape_Sphere(ClothEffect e, ClothShape *shape)
{
  const Sphere *sphere = (Sphere *)e->ctx;

  PetscFunctionBegin;
  shape->type     = "sphere";
  shape->n        = 2;
  shape->names[0] = "center";
  shape->lens[0]  = 3;
  shape->names[1] = "radius";
  shape->lens[1]  = 1;
  for (PetscInt k = 0; k < 3; k++) shape->values[0][k] = sphere->center[k];
  shape->values[1][0] = sphere->radius;
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Sphere(Cloth cloth, ClothEffect e)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);
  Sphere  *sphere;

  PetscFunctionBegin;
  PetscCall(PetscNew(&sphere));
  e->ctx            = sphere; /* ClothEffectsDestroy frees it, whatever fails below */
  sphere->center[0] = 0.5;
  sphere->center[1] = 0.0;
  sphere->center[2] = -0.8;
  sphere->radius    = 0.25;
  PetscOptionsBegin(comm, ((PetscObject)cloth)->prefix, "Sphere collider", "Cloth");
  PetscCall(ClothOptionsVec3(PetscOptionsObject, comm, "-hc_sphere_center", "Centre of the sphere x,y,z (m)", "x,y,z", sphere->center, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_sphere_radius", "Radius of the sphere (m)", CLOTH_POSITIVE, &sphere->radius, NULL));
  PetscCall(ClothColliderOptions(PetscOptionsObject, cloth, "sphere", &sphere->contact));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)cloth)));
  e->clearance = Clearance_Sphere;
  e->friction  = sphere->contact.friction;
  e->thickness = sphere->contact.thickness;
  e->shape     = Shape_Sphere;
  PetscFunctionReturn(0);
}
