/* How pinned particles move. -hc_pin_motion linear (the default) keeps a pin's velocity at
   -hc_pin_velocity, and the integrators' x += h v moves it on its straight line: nothing here runs.
   -hc_pin_motion twist splits the pins into two ends, on either side of the pins' bounding box's
   centre along its longest side, and turns each end about the axis joining the ends' centroids
   (the axis moves at -hc_pin_velocity): the end ahead along the axis by +rate t (right-handed), the
   other by -rate t, rate = -hc_pin_twist_rate, so the cloth is twisted at twice the rate. Each end's
   centroid lies on the axis, so the axis found from the initial pins at set-up is the axis of every
   later state too.

   A pinned particle follows the exact circle: before a (sub)step of h its velocity is set to the
   chord to its point at the step's end, (x(t + h) - x(t)) / h, x(t + h) its position turned by
   +-rate h about the axis (and moved by -hc_pin_velocity h), so every integrator's pinned update
   x += h v lands there and the forces inside the step see the pin where it will be. After the
   step its position is set to that point exactly (x + h v differs by round-off, bdf2's pinned
   update by more) and its velocity to the chord, so the radius is kept to round-off over any
   number of steps and the angle is rate t to round-off. The chord is the velocity that moves the
   pin from the last point to this one, as x_{n+1} = x_n + h v_{n+1} of the free particles; its
   length 2 r sin(rate h / 2) / h is the same in every step of one h, so the pins' kinetic energy
   does not jump between steps, and the initial state carries the first step's. The pins' work
   (-F . v, work.c) is counted with it. The step depends on the state and the time only, so a
   restart from a checkpoint goes on as if never stopped. */
#include "integrators.h"
#include "parallel/parallel.h"

/* v turned by angle about the unit axis a (Rodrigues' formula) */
static void Rotate(const PetscReal a[3], PetscReal angle, const PetscReal v[3], PetscReal out[3])
{
  const PetscReal c = PetscCosReal(angle), s = PetscSinReal(angle), d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
  const PetscReal axv[3] = {a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2], a[0] * v[1] - a[1] * v[0]};

  for (PetscInt k = 0; k < 3; k++) out[k] = v[k] * c + axv[k] * s + a[k] * d * (1 - c);
}

/* The pins' initial positions, this rank's block of them in input order: the rest shape scaled
   about its centroid by -hc_initial_stretch, as the distribution starts the cloth (parallel/) */
static PetscErrorCode InitialPinPosition(Cloth cloth, const PetscReal centroid[3], PetscInt k, PetscReal x[3])
{
  PetscFunctionBegin;
  for (PetscInt c = 0; c < 3; c++) x[c] = centroid[c] + cloth->shape.initial_stretch * (cloth->mesh.X[3 * k + c] - centroid[c]);
  PetscFunctionReturn(0);
}

/*
  ClothPinMotionSetUp - finds the twist's axis from the initial pins, and gives them the first
  step's velocity (once; collective)
*/
PetscErrorCode ClothPinMotionSetUp(Cloth cloth)
{
  MPI_Comm         comm        = PetscObjectComm((PetscObject)cloth);
  ClothPinTwist   *tw          = &cloth->pins.twist;
  const ClothMesh *mesh        = &cloth->mesh;
  PetscReal        centroid[3] = {0, 0, 0}, box[6] = {PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL, PETSC_MAX_REAL};
  PetscReal        sums[8] = {0, 0, 0, 0, 0, 0, 0, 0}, mid[3], g[2][3], len = 0, radius = 0;
  PetscInt         dir = 0;

  PetscFunctionBegin;
  if (cloth->pins.motion != CLOTH_PIN_TWIST || tw->known) PetscFunctionReturn(0);
  for (PetscInt k = 0; k < mesh->np; k++)
    for (PetscInt c = 0; c < 3; c++) centroid[c] += mesh->X[3 * k + c] / mesh->np_global;
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, centroid, 3, MPIU_REAL, MPIU_SUM, comm));
  /* the pins' bounding box (as min of x and of -x) and its longest side */
  for (PetscInt k = 0; k < mesh->np; k++) {
    PetscReal x[3];

    if (!mesh->pinned[k]) continue;
    PetscCall(InitialPinPosition(cloth, centroid, k, x));
    for (PetscInt c = 0; c < 3; c++) {
      box[c]     = PetscMin(box[c], x[c]);
      box[3 + c] = PetscMin(box[3 + c], -x[c]);
    }
  }
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, box, 6, MPIU_REAL, MPIU_MIN, comm));
  for (PetscInt c = 0; c < 3; c++) {
    mid[c] = 0.5 * (box[c] - box[3 + c]);
    if (-box[3 + c] - box[c] > -box[3 + dir] - box[dir]) dir = c;
  }
  /* the ends' centroids */
  for (PetscInt k = 0; k < mesh->np; k++) {
    PetscReal x[3];
    PetscInt  e;

    if (!mesh->pinned[k]) continue;
    PetscCall(InitialPinPosition(cloth, centroid, k, x));
    e = x[dir] < mid[dir] ? 0 : 1;
    for (PetscInt c = 0; c < 3; c++) sums[4 * e + c] += x[c];
    sums[4 * e + 3] += 1;
  }
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, sums, 8, MPIU_REAL, MPIU_SUM, comm));
  PetscCheck(sums[3] > 0 && sums[7] > 0, comm, PETSC_ERR_USER_INPUT,
             "-hc_pin_motion twist needs pins at two ends of the cloth (e.g. -hc_pins left,right); the %g pins of -hc_pins %s all lie at one end",
             (double)(sums[3] + sums[7]), cloth->pins.names);
  for (PetscInt e = 0; e < 2; e++)
    for (PetscInt c = 0; c < 3; c++) g[e][c] = sums[4 * e + c] / sums[4 * e + 3];
  for (PetscInt c = 0; c < 3; c++) len += PetscSqr(g[1][c] - g[0][c]);
  len = PetscSqrtReal(len);
  PetscCheck(len > 0, comm, PETSC_ERR_USER_INPUT, "-hc_pin_motion twist: the two ends of -hc_pins %s have the same centroid, so there is no axis to turn about",
             cloth->pins.names);
  for (PetscInt c = 0; c < 3; c++) {
    tw->axis[c]  = (g[1][c] - g[0][c]) / len;
    tw->point[c] = 0.5 * (g[0][c] + g[1][c]);
  }
  /* the largest radius, for the blow-up check's energy scale (blowup.c) */
  for (PetscInt k = 0; k < mesh->np; k++) {
    PetscReal x[3], d = 0, r2 = 0;

    if (!mesh->pinned[k]) continue;
    PetscCall(InitialPinPosition(cloth, centroid, k, x));
    for (PetscInt c = 0; c < 3; c++) d += (x[c] - tw->point[c]) * tw->axis[c];
    for (PetscInt c = 0; c < 3; c++) r2 += PetscSqr(x[c] - tw->point[c] - d * tw->axis[c]);
    radius = PetscMax(radius, PetscSqrtReal(r2));
  }
  PetscCallMPI(MPIU_Allreduce(MPI_IN_PLACE, &radius, 1, MPIU_REAL, MPIU_MAX, comm));
  tw->radius = radius;
  tw->known  = PETSC_TRUE;
  /* the initial state moves as the first step will: its velocity is in the initial energy */
  if (!cloth->step) PetscCall(ClothPinMotionBegin(cloth, cloth->time, cloth->dt));
  PetscCall(PetscInfo(cloth, "Twist about the axis through (%g, %g, %g) along (%g, %g, %g), pins up to %g m from it\n", (double)tw->point[0],
                      (double)tw->point[1], (double)tw->point[2], (double)tw->axis[0], (double)tw->axis[1], (double)tw->axis[2], (double)radius));
  PetscFunctionReturn(0);
}

/* Whether the pins move at all */
PetscBool ClothPinsMove(Cloth cloth)
{
  const PetscReal *u = cloth->pins.velocity;

  return (PetscBool)(cloth->layout.npinned_global && (u[0] || u[1] || u[2] || (cloth->pins.motion == CLOTH_PIN_TWIST && cloth->pins.twist_rate)));
}

/* The fastest a pin moves (m/s) */
PetscReal ClothPinsSpeed(Cloth cloth)
{
  const PetscReal *u = cloth->pins.velocity, speed = PetscSqrtReal(PetscSqr(u[0]) + PetscSqr(u[1]) + PetscSqr(u[2]));

  return cloth->pins.motion == CLOTH_PIN_TWIST ? speed + PetscAbsReal(cloth->pins.twist_rate) * cloth->pins.twist.radius : speed;
}

/*
  ClothPinMotionBegin - before the (sub)step from t to t + h: each twisted pin's point at t + h,
  and the velocity of the chord to it
*/
PetscErrorCode ClothPinMotionBegin(Cloth cloth, PetscReal t, PetscReal h)
{
  ClothPinTwist     *tw = &cloth->pins.twist;
  const PetscReal   *u  = cloth->pins.velocity;
  PetscReal          c0[3], c1[3];
  const PetscScalar *x;
  PetscScalar       *v;

  PetscFunctionBegin;
  if (cloth->pins.motion != CLOTH_PIN_TWIST) PetscFunctionReturn(0);
  PetscCall(ClothPinMotionSetUp(cloth));
  if (tw->ntarget < cloth->nlocal) {
    PetscCall(PetscFree(tw->target));
    PetscCall(PetscMalloc1(6 * cloth->nlocal, &tw->target));
    tw->ntarget = cloth->nlocal;
  }
  for (PetscInt c = 0; c < 3; c++) {
    c0[c] = tw->point[c] + u[c] * t;
    c1[c] = tw->point[c] + u[c] * (t + h);
  }
  PetscCall(VecGetArrayRead(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    PetscReal r[3], turned[3], along = 0;

    if (!cloth->pinned[l]) continue;
    for (PetscInt c = 0; c < 3; c++) r[c] = PetscRealPart(x[3 * l + c]) - c0[c];
    for (PetscInt c = 0; c < 3; c++) along += r[c] * tw->axis[c];
    Rotate(tw->axis, (along >= 0 ? 1 : -1) * cloth->pins.twist_rate * h, r, turned);
    for (PetscInt c = 0; c < 3; c++) {
      tw->target[6 * l + c]     = c1[c] + turned[c];
      tw->target[6 * l + 3 + c] = (tw->target[6 * l + c] - PetscRealPart(x[3 * l + c])) / h;
      v[3 * l + c]              = tw->target[6 * l + 3 + c];
    }
  }
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(VecRestoreArrayRead(cloth->X, &x));
  PetscCall(ClothGhostUpdate(cloth, cloth->V));
  PetscFunctionReturn(0);
}

/*
  ClothPinMotionEnd - after the (sub)step: each twisted pin exactly at its point, with the chord's
  velocity (bdf2.c's pinned velocity is its extrapolation a v - b v_prev, not the chord); the
  caller updates X's ghosts
*/
PetscErrorCode ClothPinMotionEnd(Cloth cloth)
{
  PetscScalar *x, *v;

  PetscFunctionBegin;
  if (cloth->pins.motion != CLOTH_PIN_TWIST) PetscFunctionReturn(0);
  PetscCall(VecGetArray(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  for (PetscInt l = 0; l < cloth->nlocal; l++)
    if (cloth->pinned[l])
      for (PetscInt c = 0; c < 3; c++) {
        x[3 * l + c] = cloth->pins.twist.target[6 * l + c];
        v[3 * l + c] = cloth->pins.twist.target[6 * l + 3 + c];
      }
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscCall(ClothGhostUpdate(cloth, cloth->V));
  PetscFunctionReturn(0);
}
