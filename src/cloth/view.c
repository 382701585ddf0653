/* What -hc_view prints: the set-up, the integrator's choices and its KSP */
#include "cloth.h"
#include "split/split.h"
#include "system/system.h"
#include "contact/contact.h"
#include "integrators/integrators.h"
#include "effects/effect.h"

PetscErrorCode ClothView(Cloth cloth, PetscViewer viewer)
{
  PetscBool   ascii;
  PetscMPIInt size;

  PetscFunctionBegin;
  PetscValidHeaderSpecific(cloth, CLOTH_CLASSID, 1);
  if (!viewer) PetscCall(PetscViewerASCIIGetStdout(PetscObjectComm((PetscObject)cloth), &viewer));
  PetscCall(PetscObjectTypeCompare((PetscObject)viewer, PETSCVIEWERASCII, &ascii));
  if (!ascii) PetscFunctionReturn(0);
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)cloth), &size));
  PetscCall(PetscObjectPrintClassNamePrefixType((PetscObject)cloth, viewer));
  PetscCall(PetscViewerASCIIPushTab(viewer));
  PetscCall(PetscViewerASCIIPrintf(viewer, "integrator %s, dt %g, %" PetscInt_FMT " steps, hybrid threshold %g\n", ((PetscObject)cloth)->type_name,
                                   (double)cloth->dt, cloth->steps, (double)cloth->split->threshold));
  PetscCall(PetscViewerASCIIPrintf(viewer,
                                   "particles %" PetscInt_FMT " (%" PetscInt_FMT " pinned) on %d ranks; springs structural %" PetscInt_FMT
                                   ", shear %" PetscInt_FMT ", bending %" PetscInt_FMT "\n",
                                   cloth->layout.np_global, cloth->layout.npinned_global, size, cloth->layout.counts[0], cloth->layout.counts[1],
                                   cloth->layout.counts[2]));
  if (cloth->setupcalled)
    PetscCall(PetscViewerASCIIPrintf(viewer, "partition %s: edge cut %" PetscInt_FMT " springs (%.2f%%), load imbalance %.3f\n",
                                     ClothPartitioners[cloth->layout.partitioner], cloth->layout.edge_cut,
                                     100.0 * cloth->layout.edge_cut / PetscMax(1, cloth->layout.counts[0] + cloth->layout.counts[1] + cloth->layout.counts[2]),
                                     (double)cloth->layout.load_imbalance));
  if (cloth->setupcalled && cloth->layout.implicit_imbalance[0] > 0)
    PetscCall(PetscViewerASCIIPrintf(viewer, "implicit particles of the initial split: imbalance %.3f%s (-hc_partition_weights)\n",
                                     (double)cloth->layout.implicit_imbalance[0], cloth->layout.weighted ? "" : ", kept"));
  if (cloth->layout.weighted)
    PetscCall(PetscViewerASCIIPrintf(viewer, "partitioned again weighing them: imbalance %.3f\n", (double)cloth->layout.implicit_imbalance[1]));
  for (PetscInt f = 0; f < CLOTH_NUM_FAMILIES; f++)
    PetscCall(PetscViewerASCIIPrintf(viewer, "%s: k %g, kc %g, kd %g\n", ClothSpringFamilies[f], (double)cloth->mat.family[f].k,
                                     (double)cloth->mat.family[f].kc, (double)cloth->mat.family[f].kd));
  PetscCall(PetscViewerASCIIPrintf(viewer, "effects:"));
  PetscCall(PetscViewerASCIIUseTabs(viewer, PETSC_FALSE));
  if (!cloth->effects) PetscCall(PetscViewerASCIIPrintf(viewer, " none"));
  for (ClothEffect e = cloth->effects; e; e = e->next) PetscCall(PetscViewerASCIIPrintf(viewer, " %s", e->name));
  PetscCall(PetscViewerASCIIPrintf(viewer, "\n"));
  PetscCall(PetscViewerASCIIUseTabs(viewer, PETSC_TRUE));
  PetscCall(PetscViewerASCIIPrintf(viewer, "output: %s\n", cloth->run.output[0] ? cloth->run.output : "none"));
  if (cloth->system->ksp) {
    PetscBool colliders;
    char      newton[128];

    PetscCall(ClothEffectsHaveColliders(cloth, &colliders));
    PetscCall(ClothNewtonView(cloth, newton, sizeof(newton)));
    PetscCall(PetscViewerASCIIPrintf(viewer, "implicit step: %s; failed solves: %s; contact: %s\n", newton,
                                     cloth->system->fallback ? "taken on by CG" : "stand",
                                     !colliders              ? "no collider"
                                     : cloth->contact->solve ? "in the solve"
                                                             : "projected after the step"));
    PetscCall(KSPView(cloth->system->ksp, viewer));
    PetscCall(ClothSolverView(cloth, viewer));
  }
  PetscCall(PetscViewerASCIIPopTab(viewer));
  PetscFunctionReturn(0);
}
