/* `hybrid`: the paper's locally adaptive hybrid integration. The shared semi-implicit Euler step
   (euler.c), with the paper's criterion (eq. 7) as its split, and the paper's solver, Richardson
   with SOR sweeps from the explicit guess, as its default (a solve SOR cannot converge is taken on
   by CG: -hc_ksp_fallback cg).

   The criterion, per particle i and spring family F (structural, shear, bending):
     k_F(i)  = the largest current tangent stiffness of the family-F springs at i (k when
               stretched, kc for a compressed structural spring),
     kd_F(i) = the largest damping coefficient of those springs,
     kappa_F(i) = (h / m_i) (k_F(i) h + 2 kd_F(i)).
   i passes F when kappa_F(i) <= -hc_hybrid_threshold (a family with no spring at i passes; a pinned
   particle passes everything, it does not move). A spring of family F is explicit when both its
   ends pass F, implicit otherwise, so the matrix stays symmetric. A particle an effect marks
   (self-collision's repulsion, whose Jacobian needs its row) passes no family. */
#include "integrators.h"
#include "split/split.h"
#include "system/system.h"
#include "parallel/parallel.h"
#include "effects/effect.h"

PetscErrorCode ClothSplit_Hybrid(Cloth cloth)
{
  const PetscInt  nl = cloth->nlocal, nt = nl + cloth->nghost;
  const PetscReal h = cloth->dt;
  PetscReal      *kmax, *kdmax, *bits, *ghostbits;
  PetscBool      *marked, any;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(CLOTH_NUM_FAMILIES * nl, &kmax, CLOTH_NUM_FAMILIES * nl, &kdmax));
  PetscCall(PetscMalloc3(nl, &bits, nt, &ghostbits, nl + 1, &marked));
  PetscCall(ClothFamilyStiffness(cloth, kmax, kdmax));
  PetscCall(ClothEffectsMarkImplicit(cloth, marked, &any)); /* self-collision's repulsion: its particles fail the criterion */
  for (PetscInt l = 0; l < nl; l++) {
    PetscInt pass = 0;

    cloth->split->kappa[l] = 0;
    for (PetscInt fam = 0; fam < CLOTH_NUM_FAMILIES; fam++) {
      const PetscReal kappa = cloth->pinned[l] ? 0 : (h / cloth->mass[l]) * (kmax[CLOTH_NUM_FAMILIES * l + fam] * h + 2 * kdmax[CLOTH_NUM_FAMILIES * l + fam]);

      cloth->split->kappa[l] = PetscMax(cloth->split->kappa[l], kappa);
      if (kappa <= cloth->split->threshold) pass |= 1 << fam;
    }
    bits[l] = any && marked[l] ? 0 : pass;
  }
  /* a spring's verdict needs the other end's too */
  PetscCall(ClothExchangeLabels(cloth, bits, ghostbits));
  for (PetscInt s = 0; s < cloth->springs.n; s++) {
    const PetscInt a = cloth->springs.ends[2 * s], b = cloth->springs.ends[2 * s + 1];
    const PetscInt both = (PetscInt)ghostbits[a] & (PetscInt)ghostbits[b];

    cloth->split->implicit[s] = (PetscBool)(!(both & (1 << cloth->springs.family[s])) && !(cloth->pinned[a] && cloth->pinned[b]));
  }
  PetscCall(PetscFree2(kmax, kdmax));
  PetscCall(PetscFree3(bits, ghostbits, marked));
  PetscFunctionReturn(0);
}

/* the paper: SOR sweeps from the explicit guess; the norm is computed so that -ksp_rtol holds and
   the iteration count is real (-ksp_norm_type none gives fixed sweeps) */
PetscErrorCode ClothConfigureKSP_Hybrid(Cloth cloth, KSP ksp)
{
  PC pc;

  PetscFunctionBegin;
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(KSPSetType(ksp, KSPRICHARDSON));
  PetscCall(KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED));
  PetscCall(PCSetType(pc, PCSOR));
  PetscCall(PCSORSetSymmetric(pc, SOR_LOCAL_FORWARD_SWEEP));
  PetscCall(KSPSetTolerances(ksp, 1e-6, PETSC_DEFAULT, PETSC_DEFAULT, 2000));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothCreate_Hybrid(Cloth cloth)
{
  PetscFunctionBegin;
  cloth->ops->setup        = ClothSetUp_Euler;
  cloth->ops->split        = ClothSplit_Hybrid;
  cloth->ops->configureksp = ClothConfigureKSP_Hybrid;
  cloth->ops->step         = ClothStep_Euler;
  cloth->ops->estimate     = ClothEstimate_Euler;
  cloth->ops->destroy      = ClothDestroy_Euler;
  cloth->system->fallback  = PETSC_TRUE; /* SOR stalls on stiff springs at large steps (docs/stability.md) */
  PetscFunctionReturn(0);
}
