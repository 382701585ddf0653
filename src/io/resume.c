/* What a resumed run may change. A checkpoint keeps the value of every option the run that wrote
   it read (src/options.c records them as the cloth reads them); -hc_restart compares them with its
   own. The model, the integrator and the output cadence must be the same, or steps after the
   checkpoint would be another run's while the output file describes the first. What may change is
   how long the run goes on, where it writes, what it prints, and how it solves (to the solver's
   tolerance, as the -ksp_ options and the rank count do); those changes are recorded in the output
   file. Every option not listed here is the model's: a new option is checked unless it is added. */
#include "io.h"

static const char *const may_change[] = {
  "hc_steps",
  "hc_restart",
  "hc_checkpoint",
  "hc_checkpoint_every",
  "hc_output",
  "hc_monitor",
  "hc_progress",
  "hc_view",
  "hc_test_jacobian",
  "hc_ksp_fail",
  "hc_ksp_fallback",
  "hc_initial_guess",
  "hc_subregion_solve",
  "hc_system_all_rows",
  "hc_system_pattern",
  "hc_newton_rtol",
  "hc_partition",
  "hc_partition_weights",
  "hc_rebalance",
  "hc_rebalance_threshold",
  "hc_ghost_forces",
  "hc_aij_fill",
  /* which KSP solves (the policy, issue 14): like the -ksp_ and -pc_ flags, the solve, not the physics */
  "hc_solver",
  "hc_solver_its",
  "hc_solver_direct_max",
  "hc_solver_rigid_body",
};

/* not a change worth recording: where the run reads its state and writes the next one */
static const char *const unrecorded[] = {"hc_restart", "hc_checkpoint", "hc_output", "hc_progress", "hc_view", "hc_monitor"};

static PetscBool Listed(const char key[], const char *const list[], size_t n)
{
  for (size_t i = 0; i < n; i++)
    if (!strcmp(key, list[i])) return PETSC_TRUE;
  return PETSC_FALSE;
}

/* The value of `key` in "key value" lines, copied to value; PETSC_FALSE when absent */
static PetscBool Lookup(const char *lines, const char key[], char value[], size_t len)
{
  const size_t klen = strlen(key);

  for (const char *at = lines; at && *at;) {
    const char *end = strchr(at, '\n');
    size_t      n   = end ? (size_t)(end - at) : strlen(at);

    if (n > klen && !strncmp(at, key, klen) && at[klen] == ' ') {
      n -= klen + 1;
      if (n >= len) n = len - 1;
      memcpy(value, at + klen + 1, n);
      value[n] = 0;
      return PETSC_TRUE;
    }
    at = end ? end + 1 : NULL;
  }
  value[0] = 0;
  return PETSC_FALSE;
}

/* Calls visit(key) for each key of "key value" lines */
static PetscErrorCode EachKey(const char *lines, PetscErrorCode (*visit)(const char[], void *), void *ctx)
{
  char key[256];

  PetscFunctionBegin;
  for (const char *at = lines; at && *at;) {
    const char  *space = strchr(at, ' '), *end = strchr(at, '\n');
    const size_t n = space && (!end || space < end) ? (size_t)(space - at) : 0;

    if (n && n < sizeof(key)) {
      memcpy(key, at, n);
      key[n] = 0;
      PetscCall(visit(key, ctx));
    }
    at = end ? end + 1 : NULL;
  }
  PetscFunctionReturn(0);
}

typedef struct {
  const char *theirs, *mine;
  char       *problem, *changes;
  size_t      problem_len, changes_len;
  PetscInt    differences;
} Compare;

static PetscErrorCode CompareKey(const char key[], void *ctx)
{
  Compare  *c = (Compare *)ctx;
  char      theirs[1024], mine[1024];
  PetscBool in_theirs, in_mine;
  size_t    at;

  PetscFunctionBegin;
  in_theirs = Lookup(c->theirs, key, theirs, sizeof(theirs));
  in_mine   = Lookup(c->mine, key, mine, sizeof(mine));
  if (in_theirs == in_mine && !strcmp(theirs, mine)) PetscFunctionReturn(0);
  if (Listed(key, may_change, PETSC_STATIC_ARRAY_LENGTH(may_change))) {
    if (Listed(key, unrecorded, PETSC_STATIC_ARRAY_LENGTH(unrecorded))) PetscFunctionReturn(0);
    at = strlen(c->changes);
    PetscCall(
      PetscSNPrintf(c->changes + at, c->changes_len - at, "%s-%s %s (was %s)", at ? ", " : "", key, in_mine ? mine : "unset", in_theirs ? theirs : "unset"));
    PetscFunctionReturn(0);
  }
  at = strlen(c->problem);
  if (c->differences++ < 6)
    PetscCall(PetscSNPrintf(c->problem + at, c->problem_len - at, "%s-%s %s there, %s here", at ? "; " : "", key, in_theirs ? theirs : "unset",
                            in_mine ? mine : "unset"));
  PetscFunctionReturn(0);
}

/* keys only theirs has: compared by visiting them with the roles kept */
static PetscErrorCode CompareTheirOnly(const char key[], void *ctx)
{
  Compare *c = (Compare *)ctx;
  char     value[8];

  PetscFunctionBegin;
  if (!Lookup(c->mine, key, value, sizeof(value))) PetscCall(CompareKey(key, ctx));
  PetscFunctionReturn(0);
}

/*
  ClothResumeCompare - compares the options recorded in a checkpoint (theirs, "key value" lines)
  with this run's (cloth->run.settings)

  Output: problem, "" when the run may resume, else the first difference in the model named with
  both values; cloth->run.resumed, what changed that may change ("" for nothing)
*/
PetscErrorCode ClothResumeCompare(Cloth cloth, const char path[], const char theirs[], PetscMPIInt their_ranks, char problem[], size_t len)
{
  Compare     c;
  PetscMPIInt size;
  size_t      at;

  PetscFunctionBegin;
  problem[0]            = 0;
  cloth->run.resumed[0] = 0;
  c.theirs              = theirs;
  c.mine                = cloth->run.settings;
  c.problem             = problem;
  c.problem_len         = len;
  c.changes             = cloth->run.resumed;
  c.changes_len         = sizeof(cloth->run.resumed);
  c.differences         = 0;
  PetscCall(EachKey(c.mine, CompareKey, &c));
  PetscCall(EachKey(c.theirs, CompareTheirOnly, &c));
  if (c.differences) {
    char list[3072];

    PetscCall(PetscStrncpy(list, problem, sizeof(list)));
    PetscCall(PetscSNPrintf(problem, len,
                            "-hc_restart %s was written by a run with other options: %s%s. A resumed run keeps the model, the integrator and the output "
                            "cadence: give the options of the run that wrote it (only how long it runs, where it writes, what it prints and how it solves "
                            "may change: docs/output.md)",
                            path, list, c.differences > 6 ? "; and more" : ""));
  }
  PetscCallMPI(MPI_Comm_size(PetscObjectComm((PetscObject)cloth), &size));
  if (their_ranks > 0 && their_ranks != size) {
    at = strlen(cloth->run.resumed);
    PetscCall(PetscSNPrintf(cloth->run.resumed + at, sizeof(cloth->run.resumed) - at, "%sranks %d (was %d)", at ? ", " : "", size, their_ranks));
  }
  PetscFunctionReturn(0);
}
