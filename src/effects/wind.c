/* Wind: an aerodynamic force on every triangle of the cloth's faces (a quad is two triangles,
   split along its 0-2 diagonal), from the air's velocity relative to the triangle,
     F = c A (n . u) n,   u = w(t) - (v_0 + v_1 + v_2)/3,
   with A the triangle's area and n its unit normal (drag along the normal; no lift), shared
   equally by its three corners. The wind w(t) = w0 (1 + a sin(2 pi f t)) gusts around w0.
   With -hc_wind_implicit its velocity Jacobian, each corner's own block -(c A/9) n n^T, enters
   the implicit rows (the coupling between a triangle's corners and the dependence of n on x are
   left out). */
#include "effect.h"

typedef struct {
  PetscReal w0[3], c, gust_amplitude, gust_frequency;
  PetscBool implicit;
} Wind;

static void WindAt(const Wind *wind, PetscReal t, PetscReal w[3])
{
  const PetscReal s = 1 + wind->gust_amplitude * PetscSinReal(2 * PETSC_PI * wind->gust_frequency * t);

  for (PetscInt k = 0; k < 3; k++) w[k] = s * wind->w0[k];
}

/* Triangle tri of local face f: its corners, area A, unit normal n and the normal component un of
   the relative air velocity. False when it has no owned corner or no area. */
static PetscBool TriangleAt(Cloth cloth, const PetscReal *x, const PetscReal *v, const PetscReal w[3], PetscInt f, PetscInt tri, PetscInt corner[3],
                            PetscReal *A, PetscReal n[3], PetscReal *un)
{
  const PetscInt *face = &cloth->layout.lfaces[cloth->layout.face_size * f];
  PetscReal       e1[3], e2[3], N[3];

  corner[0] = face[0];
  corner[1] = face[tri + 1];
  corner[2] = face[tri + 2];
  if (corner[0] >= cloth->nlocal && corner[1] >= cloth->nlocal && corner[2] >= cloth->nlocal) return PETSC_FALSE;
  for (PetscInt k = 0; k < 3; k++) {
    e1[k] = x[3 * corner[1] + k] - x[3 * corner[0] + k];
    e2[k] = x[3 * corner[2] + k] - x[3 * corner[0] + k];
  }
  N[0] = 0.5 * (e1[1] * e2[2] - e1[2] * e2[1]);
  N[1] = 0.5 * (e1[2] * e2[0] - e1[0] * e2[2]);
  N[2] = 0.5 * (e1[0] * e2[1] - e1[1] * e2[0]);
  *A   = PetscSqrtReal(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
  if (*A == 0) return PETSC_FALSE;
  *un = 0;
  for (PetscInt k = 0; k < 3; k++) {
    n[k] = N[k] / *A;
    *un += n[k] * (w[k] - (v[3 * corner[0] + k] + v[3 * corner[1] + k] + v[3 * corner[2] + k]) / 3);
  }
  return PETSC_TRUE;
}

/* The wind's force on the owned corners (f) or its velocity blocks (Jv), whichever is given */
static PetscErrorCode Accumulate(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f, PetscReal *Jv)
{
  const Wind    *wind = (Wind *)e->ctx;
  const PetscInt nl   = cloth->nlocal;
  PetscReal      w[3];

  PetscFunctionBegin;
  WindAt(wind, cloth->time, w);
  for (PetscInt face = 0; face < cloth->layout.nlfaces; face++)
    for (PetscInt tri = 0; tri < cloth->layout.face_size - 2; tri++) {
      PetscInt  corner[3];
      PetscReal A, n[3], un;

      if (!TriangleAt(cloth, x, v, w, face, tri, corner, &A, n, &un)) continue;
      for (PetscInt c = 0; c < 3; c++) {
        if (corner[c] >= nl) continue;
        if (f)
          for (PetscInt k = 0; k < 3; k++) f[3 * corner[c] + k] += wind->c * A * un * n[k] / 3;
        if (Jv)
          for (PetscInt i = 0; i < 3; i++)
            for (PetscInt j = 0; j < 3; j++) Jv[9 * corner[c] + 3 * i + j] -= wind->c * A * n[i] * n[j] / 9;
      }
    }
  PetscFunctionReturn(0);
}

static PetscErrorCode AddForces_Wind(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f)
{
  PetscFunctionBegin;
  PetscCall(Accumulate(e, cloth, x, v, f, NULL));
  PetscFunctionReturn(0);
}

static PetscErrorCode AddJacobian_Wind(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *Jx, PetscReal *Jv)
{
  PetscFunctionBegin;
  PetscCall(Accumulate(e, cloth, x, v, NULL, Jv));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Wind(Cloth cloth, ClothEffect e)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);
  Wind    *wind;

  PetscFunctionBegin;
  PetscCall(PetscNew(&wind));
  e->ctx      = wind; /* ClothEffectsDestroy frees it, whatever fails below */
  wind->w0[0] = 0;
  wind->w0[1] = 5;
  wind->c     = 0.5;
  PetscOptionsBegin(comm, ((PetscObject)cloth)->prefix, "Wind effect", "Cloth");
  PetscCall(ClothOptionsVec3(PetscOptionsObject, comm, "-hc_wind_velocity", "Mean wind velocity wx,wy,wz (m/s)", "wx,wy,wz", wind->w0, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_wind_coefficient", "Aerodynamic coefficient c (kg/(m^2 s)): F = c A (n.u) n per triangle",
                             CLOTH_NONNEGATIVE, &wind->c, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_wind_gust_amplitude", "Gusts: w(t) = w0 (1 + a sin(2 pi f t)), the relative amplitude a", CLOTH_ANY,
                             &wind->gust_amplitude, NULL));
  PetscCall(
    ClothOptionsReal(PetscOptionsObject, comm, "-hc_wind_gust_frequency", "Gusts: their frequency f (Hz)", CLOTH_NONNEGATIVE, &wind->gust_frequency, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_wind_implicit", "Put the wind's velocity Jacobian into the implicit rows", &wind->implicit, NULL));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(PetscObjectComm((PetscObject)cloth)));
  e->addforces   = AddForces_Wind;
  e->addjacobian = wind->implicit ? AddJacobian_Wind : NULL;
  PetscFunctionReturn(0);
}
