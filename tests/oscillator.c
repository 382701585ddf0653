static char help[] = "A single spring-mass oscillator: its period against 2 pi sqrt(m/k) for each integrator.\n";
/* Particle 0 is pinned at the origin, particle 1 (mass m) hangs on one spring of stiffness k
   (also in compression), no gravity, no damping, released stretched by 10% (-hc_initial_stretch).
   The period is measured from upward zero crossings of the displacement over 5 periods, with
   h = T/2000, and must be within 1% of 2 pi sqrt(m/k). */
#include <hycloth.h>

int main(int argc, char **argv)
{
  const PetscReal m = 0.5, k = 80, L = 1.0, T = 2 * PETSC_PI * PetscSqrtReal(m / k);
  const char     *integrators[] = {"explicit", "rk4", "implicit", "hybrid"};

  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  for (size_t t = 0; t < PETSC_STATIC_ARRAY_LENGTH(integrators); t++) {
    const PetscReal         X[6] = {0, 0, 0, L, 0, 0}, mass[2] = {m, m};
    const PetscInt          ends[2] = {0, 1}, pin = 0;
    const ClothSpringFamily fam = CLOTH_STRUCTURAL;
    const PetscReal         h   = T / 2000;
    Cloth                   cloth;
    PetscReal               prev = 0.1 * L, first = -1, last = -1;
    PetscInt                crossings = 0;
    char                    dt[32];

    PetscCall(PetscOptionsSetValue(NULL, "-hc_integrator", integrators[t]));
    PetscCall(PetscSNPrintf(dt, sizeof(dt), "%.17g", (double)h));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_dt", dt));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_ks", "80"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_kc", "80"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_kd", "0"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_effects", "none"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_pins", "none"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_initial_stretch", "1.1"));
    PetscCall(PetscOptionsSetValue(NULL, "-hc_output", "none"));
    PetscCall(PetscOptionsSetValue(NULL, "-ksp_rtol", "1e-12"));
    PetscCall(ClothCreate(PETSC_COMM_WORLD, &cloth));
    PetscCall(ClothSetParticles(cloth, 2, X, mass));
    PetscCall(ClothSetSprings(cloth, 1, ends, &fam));
    PetscCall(ClothSetPinned(cloth, 1, &pin));
    PetscCall(ClothSetFromOptions(cloth));
    PetscCall(ClothSetUp(cloth));
    for (PetscInt s = 1; s <= (PetscInt)(5.3 * T / h); s++) {
      Vec                nat;
      const PetscScalar *a;
      PetscInt           lo, hi;
      PetscReal          mine = 0, disp;

      PetscCall(ClothStep(cloth));
      PetscCall(ClothGetNaturalPositions(cloth, &nat));
      PetscCall(VecGetOwnershipRange(nat, &lo, &hi));
      PetscCall(VecGetArrayRead(nat, &a));
      if (lo <= 3 && 3 < hi) mine += a[3 - lo];
      if (lo <= 0 && 0 < hi) mine -= a[0 - lo] + L;
      PetscCall(VecRestoreArrayRead(nat, &a));
      PetscCall(VecDestroy(&nat));
      PetscCall(MPIU_Allreduce(&mine, &disp, 1, MPIU_REAL, MPIU_SUM, PETSC_COMM_WORLD));
      if (prev < 0 && disp >= 0) {
        const PetscReal tc = (s - 1 + prev / (prev - disp)) * h;

        if (first < 0) first = tc;
        else last = tc;
        crossings++;
      }
      prev = disp;
    }
    PetscCheck(crossings >= 5, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s: only %" PetscInt_FMT " crossings", integrators[t], crossings);
    {
      const PetscReal period = (last - first) / (crossings - 1);

      PetscCall(PetscPrintf(PETSC_COMM_WORLD, "%-9s period %.6f, 2 pi sqrt(m/k) %.6f, error %.3e\n", integrators[t], (double)period, (double)T,
                            (double)(PetscAbsReal(period - T) / T)));
      PetscCheck(PetscAbsReal(period - T) < 0.01 * T, PETSC_COMM_WORLD, PETSC_ERR_PLIB, "%s: period %g is not within 1%% of %g", integrators[t], (double)period,
                 (double)T);
    }
    PetscCall(ClothDestroy(&cloth));
  }
  PetscCall(PetscFinalize());
  return 0;
}
