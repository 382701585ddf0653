static char help[] = "Finite-difference checks of every spring family's force Jacobian.\n";
/* Stretched springs: df_a/dx_a, df_a/dx_b and df_a/dv_a against central differences of the force,
   relative error below 1e-6. Compressed springs: the modified Jacobian is the axial term only, so
   its axial part must match the differences (u^T J u, to 1e-6) and its transverse part must be 0. */
#include "../src/model/model.h"

static void Force(const PetscReal xa[3], const PetscReal xb[3], const PetscReal va[3], const PetscReal vb[3], PetscReal rest, ClothSpringFamily fam,
                  const ClothSpringMaterial *m, PetscReal f[3])
{
  ClothSpringEval(xa, xb, va, vb, rest, fam, m, f, NULL, NULL);
}

/* column j of d f_a / d (which)[j], which = 0: x_a, 1: x_b, 2: v_a */
static void FD(PetscReal xa[3], PetscReal xb[3], PetscReal va[3], const PetscReal vb[3], PetscReal rest, ClothSpringFamily fam, const ClothSpringMaterial *m,
               int which, PetscReal J[9])
{
  const PetscReal eps = 1e-6;
  PetscReal      *var = which == 0 ? xa : which == 1 ? xb : va;

  for (int j = 0; j < 3; j++) {
    PetscReal fp[3], fm[3], save = var[j];

    var[j] = save + eps;
    Force(xa, xb, va, vb, rest, fam, m, fp);
    var[j] = save - eps;
    Force(xa, xb, va, vb, rest, fam, m, fm);
    var[j] = save;
    for (int i = 0; i < 3; i++) J[3 * i + j] = (fp[i] - fm[i]) / (2 * eps);
  }
}

static PetscReal RelErr(const PetscReal A[9], const PetscReal B[9], PetscReal sign)
{
  PetscReal num = 0, den = 0;

  for (int i = 0; i < 9; i++) {
    num += (A[i] - sign * B[i]) * (A[i] - sign * B[i]);
    den += B[i] * B[i];
  }
  return PetscSqrtReal(num / PetscMax(den, 1e-300));
}

int main(int argc, char **argv)
{
  const ClothSpringMaterial mat = {30.0, 300.0, 0.7};
  PetscRandom               rnd;
  PetscInt                  checks = 0;

  PetscCall(PetscInitialize(&argc, &argv, NULL, help));
  PetscCall(PetscRandomCreate(PETSC_COMM_SELF, &rnd));
  PetscCall(PetscRandomSetInterval(rnd, -1, 1));
  for (PetscInt trial = 0; trial < 50; trial++) {
    for (PetscInt fam = 0; fam < CLOTH_NUM_FAMILIES; fam++) {
      for (PetscInt compressed = 0; compressed < 2; compressed++) {
        PetscReal xa[3], xb[3] = {0, 0, 0}, va[3], vb[3], dir[3], len = 0, rest, f[3], Jx[9], Jv[9], Fx[9], Fxb[9], Fv[9];

        for (int c = 0; c < 3; c++) {
          PetscCall(PetscRandomGetValueReal(rnd, &dir[c]));
          PetscCall(PetscRandomGetValueReal(rnd, &va[c]));
          PetscCall(PetscRandomGetValueReal(rnd, &vb[c]));
          PetscCall(PetscRandomGetValueReal(rnd, &xb[c]));
          len += dir[c] * dir[c];
        }
        len  = PetscSqrtReal(len) + 0.1;
        rest = compressed ? 1.5 * len : 0.6 * len;
        for (int c = 0; c < 3; c++) xa[c] = xb[c] + dir[c];
        ClothSpringEval(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &mat, f, Jx, Jv);
        FD(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &mat, 0, Fx);
        FD(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &mat, 1, Fxb);
        FD(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &mat, 2, Fv);
        PetscCheck(RelErr(Jv, Fv, 1) < 1e-6, PETSC_COMM_SELF, PETSC_ERR_PLIB, "%s damping Jacobian off by %g", ClothSpringFamilies[fam],
                   (double)RelErr(Jv, Fv, 1));
        if (!compressed) {
          /* the FD of the full force includes damping's x-dependence, which Baraff-Witkin leaves out: test with kd = 0 */
          ClothSpringMaterial m0 = mat;
          PetscReal           F0[9], F0b[9];

          m0.kd = 0;
          ClothSpringEval(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &m0, f, Jx, NULL);
          FD(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &m0, 0, F0);
          FD(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &m0, 1, F0b);
          PetscCheck(RelErr(Jx, F0, 1) < 1e-6, PETSC_COMM_SELF, PETSC_ERR_PLIB, "stretched %s: df_a/dx_a off by %g", ClothSpringFamilies[fam],
                     (double)RelErr(Jx, F0, 1));
          PetscCheck(RelErr(Jx, F0b, -1) < 1e-6, PETSC_COMM_SELF, PETSC_ERR_PLIB, "stretched %s: df_a/dx_b off by %g", ClothSpringFamilies[fam],
                     (double)RelErr(Jx, F0b, -1));
        } else {
          ClothSpringMaterial m0 = mat;
          PetscReal           F0[9], u[3], l = PetscSqrtReal(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]), axJ = 0, axF = 0,
                                 k = fam == CLOTH_STRUCTURAL ? mat.kc : mat.k;

          m0.kd = 0;
          ClothSpringEval(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &m0, f, Jx, NULL);
          FD(xa, xb, va, vb, rest, (ClothSpringFamily)fam, &m0, 0, F0);
          for (int c = 0; c < 3; c++) u[c] = dir[c] / l;
          for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
              axJ += u[i] * Jx[3 * i + j] * u[j];
              axF += u[i] * F0[3 * i + j] * u[j];
              /* exactly -k u u^T: no transverse part */
              PetscCheck(PetscAbsReal(Jx[3 * i + j] + k * u[i] * u[j]) < 1e-12 * k, PETSC_COMM_SELF, PETSC_ERR_PLIB, "compressed %s: Jacobian is not -k u u^T",
                         ClothSpringFamilies[fam]);
            }
          PetscCheck(PetscAbsReal(axJ - axF) < 1e-6 * PetscAbsReal(axF), PETSC_COMM_SELF, PETSC_ERR_PLIB, "compressed %s: axial stiffness %g, differences %g",
                     ClothSpringFamilies[fam], (double)axJ, (double)axF);
          PetscCheck(PetscAbsReal(axJ + k) < 1e-9 * k, PETSC_COMM_SELF, PETSC_ERR_PLIB, "compressed %s uses stiffness %g, not %g", ClothSpringFamilies[fam],
                     (double)-axJ, (double)k);
        }
        checks++;
      }
    }
  }
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "jacobian: %" PetscInt_FMT " spring configurations checked against finite differences\n", checks));
  PetscCall(PetscRandomDestroy(&rnd));
  PetscCall(PetscFinalize());
  return 0;
}
