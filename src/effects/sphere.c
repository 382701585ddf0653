/* A sphere collider: particles stay outside it */
#include "collide.h"

typedef struct {
  PetscReal    center[3], radius;
  ClothContact contact;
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
  MPI_Comm  comm = PetscObjectComm((PetscObject)cloth);
  Sphere   *sphere;
  PetscInt  n = 3;
  PetscBool set;

  PetscFunctionBegin;
  PetscCall(PetscNew(&sphere));
  sphere->center[0] = 0.5;
  sphere->center[1] = 0.0;
  sphere->center[2] = -0.8;
  sphere->radius    = 0.25;
  PetscOptionsBegin(comm, NULL, "Sphere collider", "Cloth");
  PetscCall(PetscOptionsRealArray("-hc_sphere_center", "Centre of the sphere x,y,z (m)", "", sphere->center, &n, &set));
  PetscCall(PetscOptionsReal("-hc_sphere_radius", "Radius of the sphere (m)", "", sphere->radius, &sphere->radius, NULL));
  PetscCall(ClothContactOptions(PetscOptionsObject, cloth, "sphere", &sphere->contact));
  PetscOptionsEnd();
  PetscCheck(!set || n == 3, comm, PETSC_ERR_USER_INPUT, "-hc_sphere_center takes 3 values x,y,z, not %" PetscInt_FMT, n);
  for (PetscInt k = 0; k < 3; k++) PetscCheck(!PetscIsInfOrNanReal(sphere->center[k]), comm, PETSC_ERR_USER_INPUT, "-hc_sphere_center: component %" PetscInt_FMT " is not finite", k);
  PetscCheck(sphere->radius > 0 && !PetscIsInfOrNanReal(sphere->radius), comm, PETSC_ERR_USER_INPUT, "-hc_sphere_radius must be finite and positive, not %g", (double)sphere->radius);
  e->ctx       = sphere;
  e->clearance = Clearance_Sphere;
  e->friction  = sphere->contact.friction;
  e->shape     = Shape_Sphere;
  PetscFunctionReturn(0);
}
