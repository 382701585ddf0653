/* The self-collision effect (-hc_effects ...,self): its options, and the two moments of a step it
   acts at. At the step's start it keeps the positions; after the step's update (and the
   colliders' projection) it corrects the end state so that the cloth does not pass through
   itself (self/: the halo, the continuous check, the response). */
#include "effect.h"
#include "self/self.h"

/* the default thickness, as a fraction of the shortest spring's rest length */
#define SELF_THICKNESS_FRACTION 0.25
/* the continuous check's margin, as a fraction of the thickness */
#define SELF_ETA_FRACTION 1e-3

typedef struct {
  ClothSelf self;
} SelfEffect;

/* The thickness and stiffness that default to the cloth's springs, once its springs are known */
static PetscErrorCode Defaults(Cloth cloth, SelfEffect *se)
{
  MPI_Comm   comm = PetscObjectComm((PetscObject)cloth);
  ClothSelf *self = &se->self;

  PetscFunctionBegin;
  if (self->thickness == 0) {
    PetscReal shortest = PETSC_MAX_REAL, global;

    for (PetscInt s = 0; s < cloth->springs.n; s++) shortest = PetscMin(shortest, cloth->springs.rest[s]);
    PetscCallMPI(MPIU_Allreduce(&shortest, &global, 1, MPIU_REAL, MPIU_MIN, comm));
    self->thickness = SELF_THICKNESS_FRACTION * global;
  }
  if (self->stiffness == 0) self->stiffness = cloth->mat.family[CLOTH_STRUCTURAL].k;
  self->eta = SELF_ETA_FRACTION * self->thickness;
  PetscFunctionReturn(0);
}

/* the start positions of the owned particles and the ghosts */
static PetscErrorCode StepBegin_Self(ClothEffect e, Cloth cloth)
{
  SelfEffect        *se   = (SelfEffect *)e->ctx;
  ClothSelf         *self = &se->self;
  const PetscInt     n    = 3 * (cloth->nlocal + cloth->nghost);
  Vec                Xl;
  const PetscScalar *x;

  PetscFunctionBegin;
  PetscCall(Defaults(cloth, se));
  if (n > self->nx0) {
    PetscCall(PetscFree(self->x0));
    PetscCall(PetscMalloc1(n, &self->x0));
    self->nx0 = n;
  }
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(VecGhostGetLocalForm(cloth->X, &Xl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(PetscArraycpy(self->x0, x, n));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(cloth->X, &Xl));
  if (self->implicit) {
    PetscCall(ClothSelfRepulsionForce(cloth, self));
    self->force_valid = PETSC_TRUE;
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode StepEnd_Self(ClothEffect e, Cloth cloth, ClothStepReport *report)
{
  ClothSelf *self = &((SelfEffect *)e->ctx)->self;

  PetscFunctionBegin;
  self->force_valid = PETSC_FALSE; /* what the step's start found is spent */
  PetscCall(ClothSelfRespond(cloth, self));
  report->self_contacts = self->contacts;
  report->self_impacts  = self->impacts;
  report->self_frozen   = self->frozen_particles;
  PetscFunctionReturn(0);
}

/* the repulsion of the step's start (-hc_self_implicit), on the owned particles; nothing outside a step */
static PetscErrorCode AddForces_Self(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f)
{
  ClothSelf *self = &((SelfEffect *)e->ctx)->self;

  PetscFunctionBegin;
  if (!self->force_valid) PetscFunctionReturn(0);
  for (PetscInt i = 0; i < 3 * cloth->nlocal; i++) f[i] += self->force[i];
  PetscFunctionReturn(0);
}

static PetscErrorCode AddJacobian_Self(ClothEffect e, Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *Jx, PetscReal *Jv)
{
  ClothSelf *self = &((SelfEffect *)e->ctx)->self;

  PetscFunctionBegin;
  if (!self->force_valid) PetscFunctionReturn(0);
  for (PetscInt i = 0; i < 9 * cloth->nlocal; i++) Jx[i] += self->jacobian[i];
  PetscFunctionReturn(0);
}

static PetscErrorCode Implicit_Self(ClothEffect e, Cloth cloth, PetscBool *marked)
{
  ClothSelf *self = &((SelfEffect *)e->ctx)->self;

  PetscFunctionBegin;
  if (!self->force_valid) PetscFunctionReturn(0);
  for (PetscInt l = 0; l < cloth->nlocal; l++) marked[l] = (PetscBool)(marked[l] || self->near[l]);
  PetscFunctionReturn(0);
}

static PetscErrorCode Destroy_Self(ClothEffect e)
{
  SelfEffect *se = (SelfEffect *)e->ctx;

  PetscFunctionBegin;
  PetscCall(ClothSelfWorldDestroy(&se->self));
  PetscCall(PetscFree(e->ctx));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectCreate_Self(Cloth cloth, ClothEffect e)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  SelfEffect *se;
  ClothSelf  *self;
  char        help[160];

  PetscFunctionBegin;
  PetscCall(PetscNew(&se));
  e->ctx                 = se; /* Destroy_Self frees it, whatever fails below */
  e->destroy             = Destroy_Self;
  self                   = &se->self;
  self->friction         = 0.2;
  self->rounds           = 8;
  self->repulsion_passes = 6;
  self->implicit         = PETSC_TRUE;
  PetscOptionsBegin(comm, ((PetscObject)cloth)->prefix, "Self-collision", "Cloth");
  PetscCall(PetscSNPrintf(help, sizeof(help), "Self-collision: pairs of the cloth closer than this are pushed apart (m) (0: %g of the shortest spring)",
                          (double)SELF_THICKNESS_FRACTION));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_self_thickness", help, CLOTH_NONNEGATIVE, &self->thickness, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_self_friction", "Self-collision: Coulomb friction coefficient between layers", CLOTH_NONNEGATIVE,
                             &self->friction, NULL));
  PetscCall(ClothOptionsReal(PetscOptionsObject, comm, "-hc_self_stiffness", "Self-collision: the repulsion's spring (N/m) (0: the structural springs' -hc_ks)",
                             CLOTH_NONNEGATIVE, &self->stiffness, NULL));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_self_rounds",
                            "Self-collision: rounds of impulses on the continuous check's collisions before the fail-safe keeps the rest in place", 0,
                            &self->rounds, NULL));
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_self_repulsion_passes",
                            "Self-collision: passes of repulsion at the corrected end (fewer when no pair is left closer than the thickness)", 1,
                            &self->repulsion_passes, NULL));
  PetscCall(ClothOptionsBool(PetscOptionsObject, "-hc_self_implicit",
                             "Self-collision: pairs closer than the thickness at a step's start also repel by a spring inside the step, its Jacobian in "
                             "the implicit rows (their particles are made implicit)",
                             &self->implicit, NULL));
  PetscOptionsEnd();
  PetscCall(ClothOptionsCheck(comm));
  PetscCall(PetscLogEventRegister("ClothSelfHalo", CLOTH_CLASSID, &self->event_halo));
  PetscCall(PetscLogEventRegister("ClothSelfBroad", CLOTH_CLASSID, &self->event_broad));
  PetscCall(PetscLogEventRegister("ClothSelfNarrow", CLOTH_CLASSID, &self->event_narrow));
  PetscCall(PetscLogEventRegister("ClothSelfResponse", CLOTH_CLASSID, &self->event_response));
  e->stepbegin = StepBegin_Self;
  if (self->implicit) {
    e->addforces   = AddForces_Self;
    e->addjacobian = AddJacobian_Self;
    e->implicit    = Implicit_Self;
  }
  e->stepend = StepEnd_Self;
  PetscFunctionReturn(0);
}
