/* The list of effects, built from -hc_effects: exactly the effects the scene names */
#include "collider.h"

static const struct {
  const char *name;
  PetscErrorCode (*create)(Cloth, ClothEffect);
} registry[] = {
  {"gravity", ClothEffectCreate_Gravity},
  {"drag",    ClothEffectCreate_Drag   },
  {"wind",    ClothEffectCreate_Wind   },
  {"plane",   ClothEffectCreate_Plane  },
  {"sphere",  ClothEffectCreate_Sphere },
  {"box",     ClothEffectCreate_Box    },
  {"self",    ClothEffectCreate_Self   },
};

/* The k-th registered effect's name, NULL past the last: each effect's options start with hc_NAME */
PetscErrorCode ClothEffectsRegisteredName(PetscInt k, const char **name)
{
  PetscFunctionBegin;
  *name = k >= 0 && k < (PetscInt)PETSC_STATIC_ARRAY_LENGTH(registry) ? registry[k].name : NULL;
  PetscFunctionReturn(0);
}

/* The effects the run has (the default included), as a restart compares them */
static PetscErrorCode RecordEffects(char *names[], PetscInt n)
{
  char text[1024] = "";

  PetscFunctionBegin;
  for (PetscInt i = 0; i < n; i++) {
    PetscCall(PetscStrlcat(text, i ? "," : "", sizeof(text)));
    PetscCall(PetscStrlcat(text, names[i], sizeof(text)));
  }
  PetscCall(ClothOptionsRecordValue("-hc_effects", "%s", text));
  PetscFunctionReturn(0);
}

/* Effect `name` at the end of the list; linked before its create function reads its options, so
   that ClothEffectsDestroy frees it when they are rejected */
static PetscErrorCode AddEffect(Cloth cloth, const char name[], const char list[], ClothEffect **tail)
{
  PetscBool match = PETSC_FALSE, none;
  size_t    k;

  PetscFunctionBegin;
  PetscCall(PetscStrcmp(name, "none", &none));
  for (k = 0; !none && k < PETSC_STATIC_ARRAY_LENGTH(registry) && !match; k++) PetscCall(PetscStrcmp(name, registry[k].name, &match));
  PetscCheck(none || match, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT, "-hc_effects: unknown effect '%s'; known effects: %s, or none", name,
             list);
  if (match) {
    ClothEffect e;
    char        event[80];

    for (ClothEffect o = cloth->effects; o; o = o->next)
      PetscCheck(strcmp(o->name, name), PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT, "-hc_effects: effect '%s' is named twice", name);
    PetscCall(PetscNew(&e));
    **tail = e;
    *tail  = &e->next;
    PetscCall(PetscStrncpy(e->name, name, sizeof(e->name)));
    PetscCall(PetscSNPrintf(event, sizeof(event), "ClothEffect_%s", name));
    PetscCall(PetscLogEventRegister(event, CLOTH_CLASSID, &e->event));
    PetscCall(registry[k - 1].create(cloth, e));
  }
  PetscFunctionReturn(0);
}

static PetscErrorCode DestroyEffect(ClothEffect *e)
{
  PetscFunctionBegin;
  if ((*e)->destroy) PetscCall((*e)->destroy(*e));
  else PetscCall(PetscFree((*e)->ctx)); /* a plain struct of parameters */
  PetscCall(PetscFree(*e));
  PetscFunctionReturn(0);
}

/* The scene's effects, made afresh from -hc_effects; the caller's forces (user.c) stay, after them */
PetscErrorCode ClothEffectsCreate(Cloth cloth)
{
  char          *names[16];
  PetscInt       n = 16;
  PetscBool      set;
  ClothEffect   *tail = &cloth->effects, kept = NULL, *kept_tail = &kept;
  char           list[256] = "";
  PetscErrorCode ierr      = 0;

  PetscFunctionBegin;
  while (cloth->effects) { /* the user forces aside, in their order */
    ClothEffect e = cloth->effects;

    cloth->effects = e->next;
    e->next        = NULL;
    if (e->user) {
      *kept_tail = e;
      kept_tail  = &e->next;
    } else PetscCall(DestroyEffect(&e));
  }
  for (size_t k = 0; k < PETSC_STATIC_ARRAY_LENGTH(registry); k++) {
    PetscCall(PetscStrlcat(list, k ? ", " : "", sizeof(list)));
    PetscCall(PetscStrlcat(list, registry[k].name, sizeof(list)));
  }
  names[0] = NULL;
  PetscOptionsBegin(PetscObjectComm((PetscObject)cloth), ((PetscObject)cloth)->prefix, "Effects", "Cloth");
  PetscCall(ClothOptionsStringArray(PetscOptionsObject, "-hc_effects", "Effects the scene calls for, comma separated, or none", names, &n, &set));
  PetscOptionsEnd();
  if (!set) {
    PetscCall(PetscStrallocpy("gravity", &names[0]));
    n = 1;
  }
  PetscCall(RecordEffects(names, n));
  ierr = ClothOptionsCheck(PetscObjectComm((PetscObject)cloth));
  /* every name is freed, whichever one is rejected */
  for (PetscInt i = 0; i < n; i++) {
    if (!ierr) ierr = AddEffect(cloth, names[i], list, &tail);
    PetscCall(PetscFree(names[i]));
  }
  while (*tail) tail = &(*tail)->next; /* (a rejected effect is on the list) */
  *tail = kept;
  PetscCall(ierr);
  PetscFunctionReturn(0);
}

/* only (NULL: every effect on every particle): only the effects with a Jacobian, and only on the
   owned particles it marks (the implicit ones: what the implicit rows hold); users: with the
   caller's forces (collective calls) */
static PetscErrorCode AddForces(Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f, const PetscBool *only, PetscBool users)
{
  const PetscInt nl = cloth->nlocal;
  PetscReal     *fe = NULL;

  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    if (!e->addforces) continue; /* a collider only constrains */
    if (only && !e->addjacobian) continue;
    if (e->user && !users) continue;
    PetscCall(PetscLogEventBegin(e->event, cloth, 0, 0, 0));
    if (only) {
      if (!fe) PetscCall(PetscMalloc1(3 * nl, &fe));
      PetscCall(PetscArrayzero(fe, 3 * nl));
      PetscCall(e->addforces(e, cloth, x, v, fe));
      for (PetscInt l = 0; l < nl; l++)
        if (only[l])
          for (PetscInt c = 0; c < 3; c++) f[3 * l + c] += fe[3 * l + c];
    } else PetscCall(e->addforces(e, cloth, x, v, f));
    PetscCall(PetscLogEventEnd(e->event, cloth, 0, 0, 0));
  }
  PetscCall(PetscFree(fe));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsAddForces(Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f, const PetscBool *only)
{
  PetscFunctionBegin;
  PetscCall(AddForces(cloth, x, v, f, only, PETSC_TRUE));
  PetscFunctionReturn(0);
}

/* The forces of the effects that have no potential (wind, drag): the cloth's energy changes by
   their work (integrators/work.c) */
PetscErrorCode ClothEffectsAddWorkForces(Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *f)
{
  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next)
    if (e->addforces && !e->energy) {
      PetscCall(PetscLogEventBegin(e->event, cloth, 0, 0, 0));
      PetscCall(e->addforces(e, cloth, x, v, f));
      PetscCall(PetscLogEventEnd(e->event, cloth, 0, 0, 0));
    }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsHaveJacobian(Cloth cloth, PetscBool *has)
{
  PetscFunctionBegin;
  *has = PETSC_FALSE;
  for (ClothEffect e = cloth->effects; e; e = e->next) *has = (PetscBool)(*has || e->addjacobian);
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsAddJacobian(Cloth cloth, const PetscReal *x, const PetscReal *v, PetscReal *Jx, PetscReal *Jv)
{
  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    if (!e->addjacobian) continue;
    PetscCall(PetscLogEventBegin(e->event, cloth, 0, 0, 0));
    PetscCall(e->addjacobian(e, cloth, x, v, Jx, Jv));
    PetscCall(PetscLogEventEnd(e->event, cloth, 0, 0, 0));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsHaveColliders(Cloth cloth, PetscBool *has)
{
  PetscFunctionBegin;
  *has = PETSC_FALSE;
  for (ClothEffect e = cloth->effects; e; e = e->next) *has = (PetscBool)(*has || e->clearance);
  PetscFunctionReturn(0);
}

/* The collider a point is closest to entering: its clearance, normal and friction (d = PETSC_MAX_REAL: no collider) */
void ClothEffectsClearance(Cloth cloth, const PetscReal x[3], PetscReal *d, PetscReal n[3], PetscReal *friction)
{
  *d = PETSC_MAX_REAL;
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    PetscReal de, ne[3];

    if (!e->clearance) continue;
    e->clearance(e, x, &de, ne);
    if (de < *d) {
      *d        = de;
      *friction = e->friction;
      for (PetscInt k = 0; k < 3; k++) n[k] = ne[k];
    }
  }
}

/* After the update: each collider in turn pushes the free particles inside it out and takes the
   velocity into it (collider.h) */
PetscErrorCode ClothEffectsConstrain(Cloth cloth, const ClothContactKind *held)
{
  PetscScalar *x, *v;
  PetscBool    any;

  PetscFunctionBegin;
  PetscCall(ClothEffectsHaveColliders(cloth, &any));
  if (!any) PetscFunctionReturn(0);
  PetscCall(VecGetArray(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    if (!e->clearance) continue;
    PetscCall(PetscLogEventBegin(e->event, cloth, 0, 0, 0));
    for (PetscInt l = 0; l < cloth->nlocal; l++) {
      PetscReal d, n[3];

      if (cloth->pinned[l]) continue;
      e->clearance(e, &x[3 * l], &d, n);
      /* a particle the solve held (held: contact/constraints.c) has had its friction */
      if (d < 0) ClothColliderResolve(held && held[l] ? 0 : e->friction, cloth->dt, -d, n, &x[3 * l], &v[3 * l]);
    }
    PetscCall(PetscLogEventEnd(e->event, cloth, 0, 0, 0));
  }
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscFunctionReturn(0);
}

/* At a substep's start and after its update: the effects that correct the step's motion */
PetscErrorCode ClothEffectsStepBegin(Cloth cloth)
{
  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    if (!e->stepbegin) continue;
    PetscCall(PetscLogEventBegin(e->event, cloth, 0, 0, 0));
    PetscCall(e->stepbegin(e, cloth));
    PetscCall(PetscLogEventEnd(e->event, cloth, 0, 0, 0));
  }
  PetscFunctionReturn(0);
}

/* The owned particles an effect needs in the implicit rows this step (marked[], owned); *any: some effect can mark */
PetscErrorCode ClothEffectsMarkImplicit(Cloth cloth, PetscBool *marked, PetscBool *any)
{
  PetscFunctionBegin;
  *any = PETSC_FALSE;
  for (ClothEffect e = cloth->effects; e; e = e->next)
    if (e->implicit) {
      if (!*any) PetscCall(PetscArrayzero(marked, cloth->nlocal));
      *any = PETSC_TRUE;
      PetscCall(e->implicit(e, cloth, marked));
    }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsStepEnd(Cloth cloth, ClothStepReport *report)
{
  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    if (!e->stepend) continue;
    PetscCall(PetscLogEventBegin(e->event, cloth, 0, 0, 0));
    PetscCall(e->stepend(e, cloth, report));
    PetscCall(PetscLogEventEnd(e->event, cloth, 0, 0, 0));
  }
  PetscFunctionReturn(0);
}

/* -hc_test_jacobian: each owned particle's velocity block of the effects' Jacobian against central
   differences of their forces, one particle and direction at a time (so the coupling between
   particles, which the blocks leave out, does not enter). Prints the largest relative error. */
PetscErrorCode ClothEffectsTestJacobian(Cloth cloth)
{
  const PetscInt     nl = cloth->nlocal, nt = nl + cloth->nghost;
  Vec                Xl, Vl;
  const PetscScalar *x, *vl;
  PetscReal         *v, *Jx, *Jv, *fp, *fm, err = 0, scale = 0, global[2], local[2];
  PetscBool          has;

  PetscFunctionBegin;
  PetscCall(ClothEffectsHaveJacobian(cloth, &has));
  if (!has) {
    PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "Effects' Jacobian test: no effect of this scene has a Jacobian\n"));
    PetscFunctionReturn(0);
  }
  PetscCall(ClothGhostUpdate(cloth, cloth->X));
  PetscCall(ClothGhostUpdate(cloth, cloth->V));
  PetscCall(VecGhostGetLocalForm(cloth->X, &Xl));
  PetscCall(VecGhostGetLocalForm(cloth->V, &Vl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(Vl, &vl));
  PetscCall(PetscMalloc5(3 * nt, &v, 9 * nl, &Jx, 9 * nl, &Jv, 3 * nt, &fp, 3 * nt, &fm));
  PetscCall(PetscArraycpy(v, vl, 3 * nt));
  PetscCall(PetscArrayzero(Jx, 9 * nl));
  PetscCall(PetscArrayzero(Jv, 9 * nl));
  PetscCall(ClothEffectsAddJacobian(cloth, x, v, Jx, Jv));
  for (PetscInt l = 0; l < nl; l++) {
    for (PetscInt j = 0; j < 3; j++) {
      const PetscReal eps = 1e-6 * (1 + PetscAbsReal(v[3 * l + j])), save = v[3 * l + j];

      PetscCall(PetscArrayzero(fp, 3 * nt));
      PetscCall(PetscArrayzero(fm, 3 * nt));
      v[3 * l + j] = save + eps;
      PetscCall(AddForces(cloth, x, v, fp, NULL, PETSC_FALSE)); /* particle by particle: no collective user force, and it has no Jacobian */
      v[3 * l + j] = save - eps;
      PetscCall(AddForces(cloth, x, v, fm, NULL, PETSC_FALSE));
      v[3 * l + j] = save;
      for (PetscInt i = 0; i < 3; i++) {
        const PetscReal fd = (fp[3 * l + i] - fm[3 * l + i]) / (2 * eps);

        err   = PetscMax(err, PetscAbsReal(fd - Jv[9 * l + 3 * i + j]));
        scale = PetscMax(scale, PetscAbsReal(fd));
      }
    }
  }
  PetscCall(PetscFree5(v, Jx, Jv, fp, fm));
  PetscCall(VecRestoreArrayRead(Vl, &vl));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(cloth->V, &Vl));
  PetscCall(VecGhostRestoreLocalForm(cloth->X, &Xl));
  local[0] = err;
  local[1] = scale;
  PetscCall(MPIU_Allreduce(local, global, 2, MPIU_REAL, MPIU_MAX, PetscObjectComm((PetscObject)cloth)));
  PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth),
                        "Effects' Jacobian test: velocity blocks against finite differences, largest error %g relative to the largest entry %g: %g\n",
                        (double)global[0], (double)global[1], (double)(global[1] > 0 ? global[0] / global[1] : global[0])));
  PetscFunctionReturn(0);
}

/* At the start: no free particle inside a collider's body (within its thickness is fine: the
   first step lifts it). One inside would be thrown out through the nearest face in one step, and
   the blow-up that follows would blame the step. */
PetscErrorCode ClothEffectsCheckStart(Cloth cloth)
{
  MPI_Comm           comm = PetscObjectComm((PetscObject)cloth);
  const PetscScalar *x;
  PetscBool          help;

  PetscFunctionBegin;
  /* -help runs the scene to list its options: with every effect named (hycloth.runs asks so for
     the defaults), the default sphere is where the default cloth hangs */
  PetscCall(PetscOptionsHasHelp(NULL, &help));
  if (help) PetscFunctionReturn(0);
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    PetscInt mine[2] = {0, PETSC_MAX_INT}, inside, first;

    if (!e->clearance) continue;
    PetscCall(VecGetArrayRead(cloth->X, &x));
    for (PetscInt l = 0; l < cloth->nlocal; l++) {
      PetscReal d, n[3];

      if (cloth->pinned[l]) continue;
      e->clearance(e, &x[3 * l], &d, n);
      if (d + e->thickness < 0) {
        mine[0]++;
        mine[1] = PetscMin(mine[1], cloth->layout.input_of_global[l]);
      }
    }
    PetscCall(VecRestoreArrayRead(cloth->X, &x));
    PetscCall(MPIU_Allreduce(&mine[0], &inside, 1, MPIU_INT, MPI_SUM, comm));
    PetscCall(MPIU_Allreduce(&mine[1], &first, 1, MPIU_INT, MPI_MIN, comm));
    PetscCheck(!inside, comm, PETSC_ERR_USER_INPUT,
               "-hc_effects %s: %" PetscInt_FMT " free particles start inside the %s (the first: particle %" PetscInt_FMT
               "); move the cloth (-hc_origin) or the collider (-hc_%s_* options) so that the cloth starts outside it",
               e->name, inside, e->name, first, e->name);
  }
  PetscFunctionReturn(0);
}

/* The size of the effects' forces on the free particles at (x, v), local forms: the sum over the
   particles of |f|, of every effect together (total) and of the one whose sum is largest
   (largest, name). Collective. */
PetscErrorCode ClothEffectsForceTotals(Cloth cloth, PetscReal *total, PetscReal *largest, const char **name)
{
  MPI_Comm           comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt     nl   = cloth->nlocal;
  Vec                Xl, Vl;
  const PetscScalar *x, *v;
  PetscReal         *f;

  PetscFunctionBegin;
  *total   = 0;
  *largest = 0;
  *name    = NULL;
  PetscCall(VecGhostGetLocalForm(cloth->X, &Xl));
  PetscCall(VecGhostGetLocalForm(cloth->V, &Vl));
  PetscCall(VecGetArrayRead(Xl, &x));
  PetscCall(VecGetArrayRead(Vl, &v));
  PetscCall(PetscMalloc1(3 * nl + 3, &f));
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    PetscReal mine = 0, sum;

    if (!e->addforces) continue;
    PetscCall(PetscArrayzero(f, 3 * nl));
    PetscCall(e->addforces(e, cloth, x, v, f));
    for (PetscInt l = 0; l < nl; l++)
      if (!cloth->pinned[l]) mine += PetscSqrtReal(PetscSqr(f[3 * l]) + PetscSqr(f[3 * l + 1]) + PetscSqr(f[3 * l + 2]));
    PetscCall(MPIU_Allreduce(&mine, &sum, 1, MPIU_REAL, MPIU_SUM, comm));
    *total += sum;
    if (sum > *largest) {
      *largest = sum;
      *name    = e->name;
    }
  }
  PetscCall(PetscFree(f));
  PetscCall(VecRestoreArrayRead(Vl, &v));
  PetscCall(VecRestoreArrayRead(Xl, &x));
  PetscCall(VecGhostRestoreLocalForm(cloth->V, &Vl));
  PetscCall(VecGhostRestoreLocalForm(cloth->X, &Xl));
  PetscFunctionReturn(0);
}

/* Hands each collider's name and shape to the writer */
PetscErrorCode ClothEffectsWriteShapes(Cloth cloth, PetscErrorCode (*write)(Cloth, const char *, const void *, void *), void *ctx)
{
  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next) {
    ClothShape shape;

    if (!e->shape) continue;
    PetscCall(PetscMemzero(&shape, sizeof(shape)));
    PetscCall(e->shape(e, &shape));
    PetscCall(write(cloth, e->name, &shape, ctx));
  }
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsEnergy(Cloth cloth, const PetscReal *x, PetscReal *energy)
{
  PetscFunctionBegin;
  for (ClothEffect e = cloth->effects; e; e = e->next)
    if (e->energy) PetscCall(e->energy(e, cloth, x, energy));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothEffectsDestroy(Cloth cloth)
{
  PetscFunctionBegin;
  while (cloth->effects) {
    ClothEffect e = cloth->effects;

    cloth->effects = e->next;
    PetscCall(DestroyEffect(&e));
  }
  PetscFunctionReturn(0);
}
