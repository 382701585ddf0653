/* Spring families: the force on end a of one spring and its 3x3 Jacobian blocks.

   With d = x_a - x_b, l = |d|, u = d/l and rest length L:
     f_a = -k (l - L) u - kd ((v_a - v_b).u) u,   f_b = -f_a
   Jx = df_a/dx_a = -k [u u^T + (1 - L/l)(I - u u^T)]   (df_a/dx_b = -Jx, df_b/dx_b = Jx)
   Jv = df_a/dv_a = -kd u u^T
   A compressed spring (l < L) keeps only the axial term, Jx = -k u u^T: the transverse term is
   negative there and would predict a force resisting bending that the true force does not have
   (METHOD.md). Structural springs compress with kc, the others with their own k. The damping
   force's dependence on x is left out of Jx, as in Baraff-Witkin. */
#include "model.h"

/* Below this fraction of the rest length the spring has no direction: no force, no Jacobian */
#define CLOTH_DEGENERATE_LENGTH 1e-12

static inline PetscReal AxialStiffness(PetscReal l, PetscReal rest, ClothSpringFamily fam, const ClothSpringMaterial *m)
{
  return (l < rest && fam == CLOTH_STRUCTURAL) ? m->kc : m->k;
}

/* The stiffness the criterion sees: the largest eigenvalue of -Jx */
PetscReal ClothSpringTangentStiffness(const PetscReal xa[3], const PetscReal xb[3], PetscReal rest, ClothSpringFamily fam, const ClothSpringMaterial *m)
{
  const PetscReal d[3] = {xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]};
  const PetscReal l    = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return AxialStiffness(l, rest, fam, m);
}

PetscReal ClothSpringEnergy(const PetscReal xa[3], const PetscReal xb[3], PetscReal rest, ClothSpringFamily fam, const ClothSpringMaterial *m)
{
  const PetscReal d[3] = {xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]};
  const PetscReal l    = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return 0.5 * AxialStiffness(l, rest, fam, m) * (l - rest) * (l - rest);
}

void ClothSpringEval(const PetscReal xa[3], const PetscReal xb[3], const PetscReal va[3], const PetscReal vb[3], PetscReal rest, ClothSpringFamily fam,
                     const ClothSpringMaterial *m, PetscReal f[3], PetscReal Jx[9], PetscReal Jv[9])
{
  const PetscReal d[3] = {xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]};
  const PetscReal l    = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  PetscReal       u[3], k, fs, vrel, transverse;

  if (l <= CLOTH_DEGENERATE_LENGTH * rest || l == 0) {
    for (int i = 0; i < 3; i++) f[i] = 0;
    if (Jx)
      for (int i = 0; i < 9; i++) Jx[i] = 0;
    if (Jv)
      for (int i = 0; i < 9; i++) Jv[i] = 0;
    return;
  }
  for (int i = 0; i < 3; i++) u[i] = d[i] / l;
  k    = AxialStiffness(l, rest, fam, m);
  vrel = (va[0] - vb[0]) * u[0] + (va[1] - vb[1]) * u[1] + (va[2] - vb[2]) * u[2];
  fs   = -k * (l - rest) - m->kd * vrel;
  for (int i = 0; i < 3; i++) f[i] = fs * u[i];
  if (Jx) {
    transverse = l < rest ? 0 : k * (1 - rest / l);
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) Jx[3 * i + j] = -(k - transverse) * u[i] * u[j] - (i == j ? transverse : 0);
  }
  if (Jv)
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++) Jv[3 * i + j] = -m->kd * u[i] * u[j];
}

/* A stretched structural spring that this step's velocity takes past its rest length into
   compression: its Jacobian is the compressed one, -kc u u^T, not the stretched k's. The force has
   a kink at the rest length, and the tangent of the side the step starts on (k, ten times softer
   by default) lets the step compress the spring as if it were soft, then counts its energy with
   kc: a pin dragged along its row at 10 m/s gained 0.2% of the cloth's energy scale in one step of
   1 ms that way (tests/test_stability.py). The rule is ours, not the paper's: -hc_compression_ahead
   false turns it off (METHOD.md's step as written). Returns whether it replaced Jx. */
PetscBool ClothSpringCompressionAhead(const PetscReal xa[3], const PetscReal xb[3], const PetscReal va[3], const PetscReal vb[3], PetscReal rest, PetscReal h,
                                      const ClothSpringMaterial *m, PetscReal Jx[9])
{
  const PetscReal d[3] = {xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]};
  const PetscReal l    = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  PetscReal       u[3], vrel = 0;

  if (l < rest || l == 0 || m->kc <= m->k) return PETSC_FALSE;
  for (int i = 0; i < 3; i++) {
    u[i] = d[i] / l;
    vrel += (va[i] - vb[i]) * u[i];
  }
  if (l + h * vrel >= rest) return PETSC_FALSE;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) Jx[3 * i + j] = -m->kc * u[i] * u[j];
  return PETSC_TRUE;
}
