/* The partition weighed by the work of the step (issue 15). The first partition counts particles;
   a hybrid step's solve works on its implicit rows, which may sit on one rank (a flag's stiff hem,
   the corner a cloth hangs from).

   -hc_partition_weights implicit: at set-up the integrator's split of the initial state says which
   particles are implicit; when the largest rank holds more than IMBALANCE times the mean of them,
   the cloth is partitioned again with them as a second weight (parallel/partition.c) and
   distributed anew. The split is left as a fresh one finds it, so the first step is the step it
   would have been.

   -hc_rebalance K: every K steps, when the largest rank holds more than -hc_rebalance_threshold
   times the mean of the step's implicit particles, the same again during the run: the state goes
   to input order, everything made for the old partition is let go (the KSPs stay, and the next
   matrix resets them), and the cloth is distributed anew from the blocks of the mesh every rank
   keeps, the state coming back from input order. */
#include "cloth.h"
#include "parallel/parallel.h"
#include "split/split.h"
#include "system/system.h"
#include "contact/contact.h"
#include "integrators/integrators.h"
#include "integrators/adapt.h"

#define IMBALANCE 1.1

/* The owned particles the split made implicit (flag[]), and the largest rank's count over the mean */
static PetscErrorCode ImplicitParticles(Cloth cloth, PetscInt flag[], PetscReal *imbalance)
{
  MPI_Comm       comm  = PetscObjectComm((PetscObject)cloth);
  const PetscInt nl    = cloth->nlocal;
  PetscInt       count = 0, total, most;
  PetscMPIInt    size;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(cloth->ops->split(cloth));
  PetscCall(PetscArrayzero(flag, nl));
  for (PetscInt s = 0; s < cloth->springs.n; s++)
    if (cloth->split->implicit[s])
      for (PetscInt e = 0; e < 2; e++) {
        const PetscInt l = cloth->springs.ends[2 * s + e];

        if (l < nl && !cloth->pinned[l]) flag[l] = 1;
      }
  for (PetscInt l = 0; l < nl; l++) count += flag[l];
  PetscCallMPI(MPIU_Allreduce(&count, &total, 1, MPIU_INT, MPI_SUM, comm));
  PetscCallMPI(MPIU_Allreduce(&count, &most, 1, MPIU_INT, MPI_MAX, comm));
  *imbalance = total ? (PetscReal)most * size / total : 0;
  /* as ClothSplitSetUp left them: the first step splits as if this never ran */
  PetscCall(PetscArrayzero(cloth->split->implicit, cloth->springs.n));
  PetscCall(PetscArrayzero(cloth->split->kappa, nl));
  PetscFunctionReturn(0);
}

/* flag[] of the owned particles to the blocks of the mesh, in input order (out: per block particle) */
static PetscErrorCode ToBlocks(Cloth cloth, const PetscInt flag[], PetscInt out[])
{
  Vec                packed;
  PetscScalar       *p;
  const PetscScalar *a;

  PetscFunctionBegin;
  PetscCall(VecDuplicate(cloth->F, &packed));
  PetscCall(VecGetArray(packed, &p));
  for (PetscInt l = 0; l < cloth->nlocal; l++) p[3 * l] = p[3 * l + 1] = p[3 * l + 2] = flag[l];
  PetscCall(VecRestoreArray(packed, &p));
  PetscCall(VecScatterBegin(cloth->layout.to_natural, packed, cloth->layout.natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(cloth->layout.to_natural, packed, cloth->layout.natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecDestroy(&packed));
  PetscCall(VecGetArrayRead(cloth->layout.natural, &a));
  for (PetscInt k = 0; k < cloth->mesh.np; k++) out[k] = (PetscInt)PetscRealPart(a[3 * k]);
  PetscCall(VecRestoreArrayRead(cloth->layout.natural, &a));
  PetscFunctionReturn(0);
}

/* Whether this partitioner weighs */
static PetscBool Weighable(Cloth cloth)
{
  const ClothPartitioner p = cloth->layout.partitioner;

  return (PetscBool)(p == CLOTH_PARTITION_METIS || p == CLOTH_PARTITION_METIS_RECURSIVE || p == CLOTH_PARTITION_PTSCOTCH);
}

PetscErrorCode ClothBalanceSetUp(Cloth cloth)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  PetscMPIInt size;
  PetscInt   *flag, *block;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  cloth->layout.weighted              = PETSC_FALSE;
  cloth->layout.implicit_imbalance[0] = cloth->layout.implicit_imbalance[1] = 0;
  if (size == 1 || !cloth->ops->split || !cloth->layout.weigh) PetscFunctionReturn(0);
  PetscCall(PetscMalloc1(cloth->nlocal, &flag));
  PetscCall(ImplicitParticles(cloth, flag, &cloth->layout.implicit_imbalance[0]));
  cloth->layout.implicit_imbalance[1] = cloth->layout.implicit_imbalance[0];
  if (cloth->layout.implicit_imbalance[0] <= IMBALANCE || !Weighable(cloth)) {
    PetscCall(PetscFree(flag));
    PetscFunctionReturn(0);
  }
  PetscCall(PetscMalloc1(cloth->mesh.np, &block));
  PetscCall(ToBlocks(cloth, flag, block));
  PetscCall(PetscFree(flag));
  PetscCall(ClothSplitReset(cloth));
  PetscCall(ClothDistributeReset(cloth));
  PetscCall(ClothDistribute(cloth, block));
  PetscCall(PetscFree(block));
  PetscCall(ClothSplitSetUp(cloth));
  cloth->layout.weighted = PETSC_TRUE;
  PetscCall(PetscMalloc1(cloth->nlocal, &flag));
  PetscCall(ImplicitParticles(cloth, flag, &cloth->layout.implicit_imbalance[1]));
  PetscCall(PetscFree(flag));
  PetscFunctionReturn(0);
}

/* What a step depends on besides the state, carried across a repartition in input order: the
   integrator's history (bdf2's previous state) and -hc_adapt_tol's past velocities */
typedef struct {
  Vec       history[2], past[2]; /* in input order (NULL: none) */
  PetscReal hprev;               /* the history's step (0: none) */
  PetscInt  npast;
} Carried;

/* while the old partition's scatter exists */
static PetscErrorCode CarryOut(Cloth cloth, Carried *c)
{
  PetscFunctionBegin;
  PetscCall(PetscMemzero(c, sizeof(*c)));
  if (cloth->ops->history) {
    Vec        prev[2];
    PetscReal *hprev;

    PetscCall(cloth->ops->history(cloth, &prev[0], &prev[1], &hprev));
    c->hprev = *hprev;
    if (c->hprev > 0)
      for (PetscInt k = 0; k < 2; k++) PetscCall(ClothToNatural(cloth, prev[k], &c->history[k]));
  }
  c->npast = cloth->adapt->past.n;
  for (PetscInt k = 0; k < c->npast; k++) PetscCall(ClothToNatural(cloth, cloth->adapt->past.v[k], &c->past[k]));
  PetscFunctionReturn(0);
}

/* into the new partition's integrator and controller, which then step on as before */
static PetscErrorCode CarryIn(Cloth cloth, Carried *c)
{
  PetscFunctionBegin;
  if (c->hprev > 0) {
    Vec        prev[2];
    PetscReal *hprev;

    PetscCall(cloth->ops->history(cloth, &prev[0], &prev[1], &hprev));
    for (PetscInt k = 0; k < 2; k++) {
      PetscCall(ClothFromNatural(cloth, c->history[k], prev[k]));
      PetscCall(VecDestroy(&c->history[k]));
    }
    *hprev = c->hprev;
  }
  for (PetscInt k = 0; k < c->npast; k++) {
    PetscCall(VecDuplicate(cloth->V, &cloth->adapt->past.v[k]));
    PetscCall(ClothFromNatural(cloth, c->past[k], cloth->adapt->past.v[k]));
    PetscCall(VecDestroy(&c->past[k]));
  }
  cloth->adapt->past.n = c->npast;
  PetscFunctionReturn(0);
}

/* -hc_rebalance: after a step, the partition again weighed by that step's implicit particles, when
   they are imbalanced past the threshold; *seconds: what it took (0: it did not) */
PetscErrorCode ClothRebalance(Cloth cloth, PetscReal *seconds)
{
  MPI_Comm       comm = PetscObjectComm((PetscObject)cloth);
  PetscMPIInt    size;
  PetscInt      *flag, *block;
  PetscLogDouble t0, t1;
  Vec            X, V;
  Carried        carried;

  PetscFunctionBegin;
  *seconds = 0;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  if (!cloth->layout.rebalance_every || cloth->step % cloth->layout.rebalance_every || size == 1 || !cloth->ops->split || !Weighable(cloth) ||
      !cloth->stats.implicit_particles)
    PetscFunctionReturn(0);
  if ((PetscReal)cloth->stats.implicit_rows_max * size / cloth->stats.implicit_particles <= cloth->layout.rebalance_threshold) PetscFunctionReturn(0);
  PetscCall(PetscTime(&t0));
  PetscCall(PetscLogEventBegin(CLOTH_Rebalance, cloth, 0, 0, 0));
  PetscCall(PetscMalloc1(cloth->nlocal, &flag));
  for (PetscInt l = 0; l < cloth->nlocal; l++) flag[l] = cloth->split->implicit_particle[l] ? 1 : 0;
  PetscCall(PetscMalloc1(cloth->mesh.np, &block));
  PetscCall(ToBlocks(cloth, flag, block));
  PetscCall(PetscFree(flag));
  /* the state in input order, while the old partition's scatter still exists */
  PetscCall(ClothToNatural(cloth, cloth->X, &X));
  PetscCall(ClothToNatural(cloth, cloth->V, &V));
  PetscCall(CarryOut(cloth, &carried));
  /* everything made for the old partition */
  if (cloth->ops->destroy) PetscCall(cloth->ops->destroy(cloth));
  PetscCall(ClothNewtonReset(cloth->newton));
  PetscCall(ClothWorkReset(cloth->blowup));
  PetscCall(ClothAdaptReset(cloth->adapt));
  PetscCall(ClothSystemReset(cloth->system));
  PetscCall(ClothContactTearDown(cloth));
  PetscCall(ClothSplitReset(cloth));
  PetscCall(ClothDistributeReset(cloth));
  /* the new one, and the state back */
  PetscCall(ClothDistribute(cloth, block));
  PetscCall(PetscFree(block));
  PetscCall(ClothFromNatural(cloth, X, cloth->X));
  PetscCall(ClothFromNatural(cloth, V, cloth->V));
  PetscCall(VecDestroy(&X));
  PetscCall(VecDestroy(&V));
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothGhostUpdate(cloth, cloth->V));
  PetscCall(ClothSplitSetUp(cloth));
  if (cloth->ops->setup) PetscCall(cloth->ops->setup(cloth));
  PetscCall(CarryIn(cloth, &carried));
  PetscCall(ClothContactSetUp(cloth)); /* the system's KSPs stayed: the next matrix resets them */
  cloth->layout.rebalances++;
  PetscCall(PetscLogEventEnd(CLOTH_Rebalance, cloth, 0, 0, 0));
  PetscCall(PetscTime(&t1));
  *seconds = t1 - t0;
  PetscFunctionReturn(0);
}
