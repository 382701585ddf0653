/* An axis-aligned box collider (a table): particles stay outside it. One inside is pushed out
   through the nearest face. */
#include "collider.h"

typedef struct {
  PetscReal            lo[3], hi[3];
  ClothColliderSurface contact;
} Box;

/* Outside the box grown by the thickness: the distance to it, along the direction from its
   nearest point. Inside: minus the depth below the nearest face, along that face's normal. */
static void Clearance_Box(ClothEffect e, const PetscReal x[3], PetscReal *d, PetscReal n[3])
{
  const Box      *box = (Box *)e->ctx;
  const PetscReal t   = box->contact.thickness;
  PetscReal       out[3], dist2 = 0, depth = PETSC_MAX_REAL;
  PetscInt        axis = 0, side = 0;

  for (PetscInt k = 0; k < 3; k++) {
    const PetscReal below = x[k] - (box->lo[k] - t), above = (box->hi[k] + t) - x[k];

    out[k] = below < 0 ? below : (above < 0 ? -above : 0);
    dist2 += out[k] * out[k];
    if (below < depth) {
      depth = below;
      axis  = k;
      side  = -1;
    }
    if (above < depth) {
      depth = above;
      axis  = k;
      side  = 1;
    }
  }
  if (dist2 > 0) {
    const PetscReal dist = PetscSqrtReal(dist2);

    *d = dist;
    for (PetscInt k = 0; k < 3; k++) n[k] = out[k] / dist;
    return;
  }
  *d = -depth;
  for (PetscInt k = 0; k < 3; k++) n[k] = k == axis ? side : 0;
}

/* a mesh of its 8 corners (corner k has bit 0, 1, 2 of k for x, y, z at hi) and 6 quad faces */
static PetscErrorCode Shape_Box(ClothEffect e, ClothShape *shape)
{
  const Box     *box       = (Box *)e->ctx;
  const PetscInt faces[24] = {0, 1, 3, 2, 4, 5, 7, 6, 0, 1, 5, 4, 2, 3, 7, 6, 0, 2, 6, 4, 1, 3, 7, 5};

  PetscFunctionBegin;
  shape->type     = "mesh";
  shape->n        = 2;
  shape->names[0] = "vertices";
  shape->lens[0]  = 24;
  shape->cols[0]  = 3;
  shape->names[1] = "faces";
  shape->lens[1]  = 24;
  shape->cols[1]  = 4;
  for (PetscInt k = 0; k < 8; k++)
    for (PetscInt c = 0; c < 3; c++) shape->values[0][3 * k + c] = (k >> c) & 1 ? box->hi[c] : box->lo[c];
  for (PetscInt i = 0; i < 24; i++) shape->values[1][i] = faces[i];
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Box(Cloth cloth, ClothEffect e)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);
  Box     *box;

  PetscFunctionBegin;
  PetscCall(PetscNew(&box));
  e->ctx     = box; /* ClothEffectsDestroy frees it, whatever fails below */
  box->lo[0] = 0.2;
  box->lo[1] = 0.2;
  box->lo[2] = -1.0;
  box->hi[0] = 0.8;
  box->hi[1] = 0.8;
  box->hi[2] = -0.2;
  PetscOptionsBegin(comm, ((PetscObject)cloth)->prefix, "Box collider", "Cloth");
  PetscCall(ClothOptionsVec3(PetscOptionsObject, comm, "-hc_box_min", "The box's lowest corner x,y,z (m)", "x,y,z", box->lo, NULL));
  PetscCall(ClothOptionsVec3(PetscOptionsObject, comm, "-hc_box_max", "The box's highest corner x,y,z (m)", "x,y,z", box->hi, NULL));
  PetscCall(ClothColliderOptions(PetscOptionsObject, cloth, "box", &box->contact));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)cloth)));
  for (PetscInt k = 0; k < 3; k++)
    PetscCheck(box->lo[k] < box->hi[k] && !PetscIsInfOrNanReal(box->lo[k]) && !PetscIsInfOrNanReal(box->hi[k]), comm, PETSC_ERR_USER_INPUT,
               "-hc_box_min must be below -hc_box_max in every component: component %" PetscInt_FMT " has %g and %g", k, (double)box->lo[k],
               (double)box->hi[k]);
  e->clearance = Clearance_Box;
  e->friction  = box->contact.friction;
  e->thickness = box->contact.thickness;
  e->shape     = Shape_Box;
  PetscFunctionReturn(0);
}
