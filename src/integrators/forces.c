/* Forces on owned particles (springs, then the scene's effects) and the energies */
#include "integrators.h"
#include "split/split.h"
#include "effects/effect.h"
#include "model/model.h"

/* F = f(X, V) on owned particles. Updates the ghosts of X and V first.
   -hc_ghost_forces reverse (default): each spring is computed once, by the rank of its first end,
   which adds to both ends; the ghosts' shares are then added to their owners (reverse scatter-add).
   redundant: every spring with an owned end is computed, and one that crosses ranks is computed on
   both; each rank adds only to its own ends, with no communication.
   implicit_only: only what the implicit system holds, the implicit springs and, on implicit
   particles, the effects that have a Jacobian (the Newton iterations' residual, newton.c). */
static PetscErrorCode ComputeForces(Cloth cloth, Vec X, Vec V, Vec F, PetscBool implicit_only)
{
  Vec                Xl, Vl, Fl;
  const PetscScalar *x, *v;
  PetscScalar       *f;
  const PetscInt     nl = cloth->nlocal, nt = cloth->layout.reverse_forces ? nl + cloth->nghost : nl;

  PetscFunctionBegin;
  PetscCall(ClothGhostUpdate(cloth, X));
  PetscCall(ClothGhostUpdate(cloth, V));
  PetscCall(PetscLogEventBegin(CLOTH_Forces, cloth, 0, 0, 0));
  PetscCall(VecGhostGetLocalForm(X, &Xl));
  PetscCall(VecGhostGetLocalForm(V, &Vl));
  PetscCall(VecGhostGetLocalForm(F, &Fl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(Vl, &v));
  PetscCall(VecGetArray(Fl, &f));
  for (PetscInt i = 0; i < 3 * (nl + cloth->nghost); i++) f[i] = 0;
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];
    PetscReal      fa[3];

    if (cloth->layout.reverse_forces && a >= nl) continue; /* the other rank computes it */
    if (implicit_only && !cloth->split->implicit[s]) continue;
    ClothSpringEval(&x[3 * a], &x[3 * b], &v[3 * a], &v[3 * b], cloth->springs.rest[s], cloth->springs.family[s], ClothSpringMaterialOf(cloth, s), fa, NULL,
                    NULL);
    if (a < nt)
      for (PetscInt c = 0; c < 3; c++) f[3 * a + c] += fa[c];
    if (b < nt)
      for (PetscInt c = 0; c < 3; c++) f[3 * b + c] -= fa[c];
  }
  PetscCall(ClothEffectsAddForces(cloth, x, v, f, implicit_only ? cloth->split->implicit_particle : NULL));
  PetscCall(VecRestoreArray(Fl, &f));
  PetscCall(VecRestoreArrayRead(Vl, &v));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(F, &Fl));
  PetscCall(VecGhostRestoreLocalForm(V, &Vl));
  PetscCall(VecGhostRestoreLocalForm(X, &Xl));
  PetscCall(PetscLogEventEnd(CLOTH_Forces, cloth, 0, 0, 0));
  PetscCall(PetscLogFlops(40.0 * cloth->springs.n));
  if (cloth->layout.reverse_forces) {
    PetscCall(PetscLogEventBegin(CLOTH_Ghost, cloth, 0, 0, 0));
    PetscCall(VecGhostUpdateBegin(F, ADD_VALUES, SCATTER_REVERSE));
    PetscCall(VecGhostUpdateEnd(F, ADD_VALUES, SCATTER_REVERSE));
    PetscCall(PetscLogEventEnd(CLOTH_Ghost, cloth, 0, 0, 0));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothComputeForces(Cloth cloth, Vec X, Vec V, Vec F)
{
  PetscFunctionBegin;
  PetscCall(ComputeForces(cloth, X, V, F, PETSC_FALSE));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothComputeImplicitForces(Cloth cloth, Vec X, Vec V, Vec F)
{
  PetscFunctionBegin;
  PetscCall(ComputeForces(cloth, X, V, F, PETSC_TRUE));
  PetscFunctionReturn(0);
}

/* Kinetic and potential (elastic + effects) energy of the whole cloth at (X, V), whose ghosts must
   be current. Each spring is counted once: by the rank that owns its first end. */
PetscErrorCode ClothComputeEnergiesAt(Cloth cloth, Vec X, Vec V, PetscReal *kinetic, PetscReal *potential)
{
  Vec                Xl;
  const PetscScalar *x, *v;
  PetscReal          e[2] = {0, 0}, g[2];

  PetscFunctionBegin;
  PetscCall(VecGhostGetLocalForm(X, &Xl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(V, &v));
  for (PetscInt l = 0; l < cloth->nlocal; l++) e[0] += 0.5 * cloth->mass[l] * (v[3 * l] * v[3 * l] + v[3 * l + 1] * v[3 * l + 1] + v[3 * l + 2] * v[3 * l + 2]);
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];

    if (a < cloth->nlocal) e[1] += ClothSpringEnergy(&x[3 * a], &x[3 * b], cloth->springs.rest[s], cloth->springs.family[s], ClothSpringMaterialOf(cloth, s));
  }
  PetscCall(ClothEffectsEnergy(cloth, x, &e[1]));
  PetscCall(VecRestoreArrayRead(V, &v));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(X, &Xl));
  PetscCall(MPIU_Allreduce(e, g, 2, MPIU_REAL, MPIU_SUM, PetscObjectComm((PetscObject)cloth)));
  *kinetic   = g[0];
  *potential = g[1];
  PetscFunctionReturn(0);
}

/* The same of the cloth's current state */
PetscErrorCode ClothComputeEnergies(Cloth cloth, PetscReal *kinetic, PetscReal *potential)
{
  PetscFunctionBegin;
  PetscCall(ClothComputeEnergiesAt(cloth, cloth->X, cloth->V, kinetic, potential));
  PetscFunctionReturn(0);
}
