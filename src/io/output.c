/* Output: one HDF5 file, written in parallel through MPI-IO, and an XDMF file beside it that
   ParaView opens as an animation. Layout (docs/output.md):
     /            attributes: particles, springs_*, integrator, dt, options, complete, ...
     /mesh        rest_position, mass, springs, spring_family, quads or triangles, pinned (input order)
     /steps/NNNNNN/position, velocity (input order), attributes time, step
     /stats       one row per step (compound)
   Every dataset carries its checksum (attribute crc32, h5io.c), written with its data.
   The root attribute `complete` is 0 until the run ends well; the file is flushed and the XDMF
   rewritten (write, then rename) after every output step, so a run that stops early leaves a
   file that opens, holds every step written so far, and says it is incomplete. */
#include "effects/effect.h"
#include "io.h"
#include "h5io.h"
#include "split/split.h"
#include "integrators/integrators.h"
#include "parallel/parallel.h"
#include <unistd.h>
#include <ctype.h>

#define OUTPUT_FORMAT "hycloth 1"

typedef struct {
  int    step;
  double time, kinetic_energy, potential_energy;
  int    implicit_particles, subregions, largest_subregion, crossing_subregions, ksp_iterations;
  double ksp_residual;
  int    ksp_reason, newton_iterations, contacts, ksp_fallbacks, solver;
  double newton_residual, wall_seconds, solver_estimate;
  int    implicit_rows_min, implicit_rows_max;
  double rebalance_seconds;
  int    subregions_rank_min, subregions_rank_max, stiff_subregions;
  double external_work;
  int    substeps, rejected_substeps, integrator_fallbacks, self_contacts, self_impacts, self_frozen;
  double dt_min, dt_max, error_estimate;
} StatsRow;

struct _ClothOutput {
  hid_t      file, stats, stats_type, stats_file_type; /* rows in memory; as stored, packed */
  char       h5[PETSC_MAX_PATH_LEN], xmf[PETSC_MAX_PATH_LEN];
  PetscInt   nframes, maxframes, *frame_step;
  PetscReal *frame_time;
  StatsRow  *rows; /* written at the next output step */
  PetscInt   nrows, maxrows;
  hsize_t    stats_written;
  PetscBool  dirty;         /* written to since the last flush: closing the file would write a half step */
  PetscBool  stats_checked; /* /stats has a checksum (not in a file from before them) */
  unsigned   stats_crc;     /* of the rows written */
};

#define OUTCHECK(call, what) ClothH5Check(cloth, call, cloth->out->h5, what)

/* A dataset of rows x cols, each rank writing its block of rows (from row `start`, `n` of them) in
   one collective call, with its checksum */
static PetscErrorCode WriteBlockDataset(Cloth cloth, hid_t group, const char *name, hid_t type, hsize_t rows, hsize_t cols, hsize_t start, hsize_t n,
                                        const void *data)
{
  hsize_t dims[2] = {rows, cols}, offset[2] = {start, 0}, count[2] = {n, cols};
  hid_t   fspace = H5Screate_simple(cols > 1 ? 2 : 1, dims, NULL), mspace = H5Screate_simple(cols > 1 ? 2 : 1, count, NULL), dset, dxpl;

  PetscFunctionBegin;
  dset = H5Dcreate2(group, name, type, fspace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  OUTCHECK(dset, "create a dataset");
  if (n) H5Sselect_hyperslab(fspace, H5S_SELECT_SET, offset, NULL, count, NULL);
  else { /* a rank with none of the rows still takes part */ H5Sselect_none(fspace);
    H5Sselect_none(mspace);
  }
  dxpl = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  if (rows) OUTCHECK(H5Dwrite(dset, type, mspace, fspace, dxpl, data), "write the mesh");
  PetscCall(ClothH5WriteChecksum(cloth, cloth->out->h5, dset, data, n * cols * H5Tget_size(type)));
  H5Pclose(dxpl);
  H5Dclose(dset);
  H5Sclose(mspace);
  H5Sclose(fspace);
  PetscFunctionReturn(0);
}

/* /mesh in input order, written collectively from the ranks' blocks (no rank holds it whole) */
static PetscErrorCode WriteMesh(Cloth cloth)
{
  const ClothMesh *mesh = &cloth->mesh;
  const hsize_t    np = mesh->np_global, ns = mesh->ns_global, nf = mesh->nfaces_global, p0 = mesh->p0, s0 = mesh->s0, f0 = mesh->f0;
  PetscInt        *pinned, *family, npinned = 0, pin0;
  hid_t            group;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(mesh->np + 1, &pinned, mesh->ns + 1, &family));
  for (PetscInt k = 0; k < mesh->np; k++)
    if (mesh->pinned[k]) pinned[npinned++] = mesh->p0 + k;
  for (PetscInt k = 0; k < mesh->ns; k++) family[k] = mesh->family[k];
  PetscCallMPI(MPI_Scan(&npinned, &pin0, 1, MPIU_INT, MPI_SUM, PetscObjectComm((PetscObject)cloth)));
  pin0 -= npinned; /* the pins of the blocks before this one */
  group = H5Gcreate2(cloth->out->file, "mesh", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  OUTCHECK(group, "create /mesh");
  PetscCall(WriteBlockDataset(cloth, group, "rest_position", H5T_NATIVE_DOUBLE, np, 3, p0, mesh->np, mesh->X));
  PetscCall(WriteBlockDataset(cloth, group, "mass", H5T_NATIVE_DOUBLE, np, 1, p0, mesh->np, mesh->mass));
  PetscCall(WriteBlockDataset(cloth, group, "springs", H5T_NATIVE_PETSCINT, ns, 2, s0, mesh->ns, mesh->ends));
  PetscCall(WriteBlockDataset(cloth, group, "spring_family", H5T_NATIVE_PETSCINT, ns, 1, s0, mesh->ns, family));
  PetscCall(
    WriteBlockDataset(cloth, group, mesh->face_size == 4 ? "quads" : "triangles", H5T_NATIVE_PETSCINT, nf, mesh->face_size, f0, mesh->nfaces, mesh->faces));
  PetscCall(WriteBlockDataset(cloth, group, "pinned", H5T_NATIVE_PETSCINT, cloth->layout.npinned_global, 1, pin0, npinned, pinned));
  PetscCall(WriteBlockDataset(cloth, group, "region", H5T_NATIVE_PETSCINT, np, 1, p0, mesh->np, mesh->region));
  {
    const char *names = "0 structural, 1 shear, 2 bending";
    PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, group, "spring_families", names));
  }
  H5Gclose(group);
  PetscCall(PetscFree2(pinned, family));
  PetscFunctionReturn(0);
}

/* /colliders/<name>: the collider's type and shape, for pictures (docs/output.md) */
static PetscErrorCode WriteShape(Cloth cloth, const char *name, const void *s, void *ctx)
{
  const ClothShape *shape     = (const ClothShape *)s;
  hid_t             colliders = *(hid_t *)ctx, group;

  PetscFunctionBegin;
  group = H5Gcreate2(colliders, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  OUTCHECK(group, "create a collider group");
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, group, "type", shape->type));
  for (PetscInt i = 0; i < shape->n; i++) {
    const hsize_t cols = shape->cols[i] > 1 ? (hsize_t)shape->cols[i] : 1, dims[2] = {(hsize_t)shape->lens[i] / cols, cols};
    hid_t space = H5Screate_simple(cols > 1 ? 2 : 1, dims, NULL), attr = H5Acreate2(group, shape->names[i], H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);

    OUTCHECK(attr, "create a collider attribute");
    OUTCHECK(H5Awrite(attr, H5T_NATIVE_DOUBLE, shape->values[i]), "write a collider attribute");
    H5Aclose(attr);
    H5Sclose(space);
  }
  H5Gclose(group);
  PetscFunctionReturn(0);
}

static PetscErrorCode AddFrame(struct _ClothOutput *, PetscInt, PetscReal);
static PetscErrorCode WriteXDMF(Cloth);

/* The compound type of a /stats row */
static hid_t StatsType(void)
{
  hid_t type = H5Tcreate(H5T_COMPOUND, sizeof(StatsRow));

#define STATS_FIELD(name, t) H5Tinsert(type, #name, HOFFSET(StatsRow, name), t)
  STATS_FIELD(step, H5T_NATIVE_INT);
  STATS_FIELD(time, H5T_NATIVE_DOUBLE);
  STATS_FIELD(kinetic_energy, H5T_NATIVE_DOUBLE);
  STATS_FIELD(potential_energy, H5T_NATIVE_DOUBLE);
  STATS_FIELD(implicit_particles, H5T_NATIVE_INT);
  STATS_FIELD(subregions, H5T_NATIVE_INT);
  STATS_FIELD(largest_subregion, H5T_NATIVE_INT);
  STATS_FIELD(crossing_subregions, H5T_NATIVE_INT);
  STATS_FIELD(ksp_iterations, H5T_NATIVE_INT);
  STATS_FIELD(ksp_residual, H5T_NATIVE_DOUBLE);
  STATS_FIELD(ksp_reason, H5T_NATIVE_INT);
  STATS_FIELD(newton_iterations, H5T_NATIVE_INT);
  STATS_FIELD(newton_residual, H5T_NATIVE_DOUBLE);
  STATS_FIELD(contacts, H5T_NATIVE_INT);
  STATS_FIELD(ksp_fallbacks, H5T_NATIVE_INT);
  STATS_FIELD(wall_seconds, H5T_NATIVE_DOUBLE);
  STATS_FIELD(solver, H5T_NATIVE_INT);
  STATS_FIELD(solver_estimate, H5T_NATIVE_DOUBLE);
  STATS_FIELD(implicit_rows_min, H5T_NATIVE_INT);
  STATS_FIELD(implicit_rows_max, H5T_NATIVE_INT);
  STATS_FIELD(rebalance_seconds, H5T_NATIVE_DOUBLE);
  STATS_FIELD(subregions_rank_min, H5T_NATIVE_INT);
  STATS_FIELD(subregions_rank_max, H5T_NATIVE_INT);
  STATS_FIELD(stiff_subregions, H5T_NATIVE_INT);
  STATS_FIELD(external_work, H5T_NATIVE_DOUBLE);
  STATS_FIELD(substeps, H5T_NATIVE_INT);
  STATS_FIELD(rejected_substeps, H5T_NATIVE_INT);
  STATS_FIELD(integrator_fallbacks, H5T_NATIVE_INT);
  STATS_FIELD(dt_min, H5T_NATIVE_DOUBLE);
  STATS_FIELD(dt_max, H5T_NATIVE_DOUBLE);
  STATS_FIELD(error_estimate, H5T_NATIVE_DOUBLE);
  STATS_FIELD(self_contacts, H5T_NATIVE_INT);
  STATS_FIELD(self_impacts, H5T_NATIVE_INT);
  STATS_FIELD(self_frozen, H5T_NATIVE_INT);
#undef STATS_FIELD
  return type;
}

/* After a restart: a line "step S: what changed" per restart (io/resume.c says what may change) */
static PetscErrorCode RecordResumed(Cloth cloth)
{
  const size_t len = 1 << 16;
  char        *all;
  size_t       at;

  PetscFunctionBegin;
  if (cloth->run.restart_step < 0) PetscFunctionReturn(0);
  PetscCall(PetscMalloc1(len, &all));
  PetscCall(ClothH5ReadStringAttribute(cloth, cloth->out->file, "resumed", all, len));
  at = strlen(all);
  PetscCall(PetscSNPrintf(all + at, len - at, "step %" PetscInt_FMT ": %s\n", cloth->run.restart_step,
                          cloth->run.resumed[0] ? cloth->run.resumed : "no option changed"));
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "resumed", all));
  PetscCall(PetscFree(all));
  PetscFunctionReturn(0);
}

/* The root attribute options: the database as PETSc lists it ("-name value -flag ..."); for a
   cloth with an options prefix only the options under it, named without it, so that the file reads
   as the executable's would (the other entries are other cloths' or the process's) */
static PetscErrorCode OptionsOfCloth(Cloth cloth, char **mine)
{
  const char *prefix = ((PetscObject)cloth)->prefix;
  char       *all, *token, *save = NULL;
  size_t      len, at = 0;
  PetscBool   keep = PETSC_FALSE;

  PetscFunctionBegin;
  PetscCall(PetscOptionsGetAll(NULL, &all));
  if (!prefix || !prefix[0]) {
    *mine = all;
    PetscFunctionReturn(0);
  }
  PetscCall(PetscStrlen(all, &len));
  PetscCall(PetscCalloc1(len + 1, mine));
  len = strlen(prefix);
  for (token = strtok_r(all, " ", &save); token; token = strtok_r(NULL, " ", &save)) {
    /* a name is a dash and a letter; anything else (0,0,-9.81 or -1.5) is the value of the name before it */
    if (token[0] == '-' && (isalpha((unsigned char)token[1]) || token[1] == '_')) {
      keep = (PetscBool)!strncmp(token + 1, prefix, len);
      if (keep) at += (size_t)sprintf(*mine + at, "%s-%s", at ? " " : "", token + 1 + len);
    } else if (keep) at += (size_t)sprintf(*mine + at, " %s", token);
  }
  PetscCall(PetscFree(all));
  PetscFunctionReturn(0);
}

/* A /stats row as the file stores it: the fields in their order without the struct's padding,
   so that the checksum covers values only */
static hid_t StatsFileType(hid_t type)
{
  const int n    = H5Tget_nmembers(type);
  size_t    size = 0, offset = 0;
  hid_t     packed;

  for (int i = 0; i < n; i++) {
    hid_t t = H5Tget_member_type(type, i);

    size += H5Tget_size(t);
    H5Tclose(t);
  }
  packed = H5Tcreate(H5T_COMPOUND, size);
  for (int i = 0; i < n; i++) {
    hid_t t    = H5Tget_member_type(type, i);
    char *name = H5Tget_member_name(type, i);

    H5Tinsert(packed, name, offset, t);
    offset += H5Tget_size(t);
    H5free_memory(name);
    H5Tclose(t);
  }
  return packed;
}

/* Rows (rank 0's; none elsewhere) into the checksum of /stats, as the file stores them */
static PetscErrorCode StatsChecksum(Cloth cloth, const StatsRow *rows, size_t n)
{
  struct _ClothOutput *out  = cloth->out;
  const size_t         size = H5Tget_size(out->stats_file_type);
  char                *buf, *bkg;
  PetscMPIInt          rank;
  herr_t               err = 0;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)cloth), &rank));
  if (rank) n = 0;
  PetscCall(PetscMalloc1(n * sizeof(StatsRow) + 1, &buf));
  PetscCall(PetscCalloc1(n * sizeof(StatsRow) + 1, &bkg));
  if (n) {
    PetscCall(PetscArraycpy(buf, (const char *)rows, n * sizeof(StatsRow)));
    err = H5Tconvert(out->stats_type, out->stats_file_type, n, buf, bkg, H5P_DEFAULT);
  }
  OUTCHECK(err, "pack the /stats rows");
  PetscCall(ClothH5Checksum(cloth, buf, n * size, &out->stats_crc));
  PetscCall(PetscFree(bkg));
  PetscCall(PetscFree(buf));
  PetscFunctionReturn(0);
}

static PetscErrorCode WriteStatsChecksum(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->stats, CLOTH_H5_CHECKSUM, H5T_NATIVE_UINT, &cloth->out->stats_crc));
  PetscFunctionReturn(0);
}

/* -hc_restart, and -hc_output is already there: the file of the run being resumed. It must hold
   the checkpoint's step; the steps after it (written after the checkpoint, before the run stopped)
   and their stats rows are dropped, and the run goes on appending, so that the file ends up as
   the uninterrupted run's. Anything else is refused and left as it is. */
static PetscErrorCode OutputReopen(Cloth cloth)
{
  MPI_Comm             comm = PetscObjectComm((PetscObject)cloth);
  struct _ClothOutput *out  = cloth->out;
  const PetscInt       ckpt = cloth->run.restart_step;
  char                 format[64], name[32];
  hid_t                fapl, steps, stype, space;
  hsize_t              nstats, keep = 0;
  H5G_info_t           info;
  PetscInt             particles, first = 0, restarts = 0;
  int                  zero = 0, *rowstep, last;
  herr_t               read;

  PetscFunctionBegin;
  fapl      = ClothH5FileAccess(cloth);
  out->file = H5Fopen(out->h5, H5F_ACC_RDWR, fapl);
  H5Pclose(fapl);
  PetscCheck(out->file >= 0, comm, PETSC_ERR_FILE_OPEN,
             "-hc_output %s exists but cannot be opened to go on with the restarted run (not HDF5, or not writable?): give -hc_output another name", out->h5);
  PetscCall(ClothH5ReadStringAttribute(cloth, out->file, "format", format, sizeof(format)));
  PetscCheck(!strcmp(format, OUTPUT_FORMAT), comm, PETSC_ERR_USER_INPUT,
             "-hc_output %s exists and is not hycloth output: give -hc_output another name to keep it", out->h5);
  PetscCall(ClothH5ReadAttribute(cloth, out->h5, out->file, "particles", H5T_NATIVE_PETSCINT, &particles));
  PetscCall(PetscSNPrintf(name, sizeof(name), "steps/%06d", (int)ckpt));
  PetscCheck(particles == cloth->layout.np_global && H5Lexists(out->file, "steps", H5P_DEFAULT) > 0 && H5Lexists(out->file, name, H5P_DEFAULT) > 0, comm,
             PETSC_ERR_USER_INPUT,
             "-hc_output %s does not hold step %" PetscInt_FMT
             ", where -hc_restart %s resumes: it is another run's output; give -hc_output another name to keep it",
             out->h5, ckpt, cloth->run.restart);
  if (H5Aexists(out->file, "first_step") > 0) PetscCall(ClothH5ReadAttribute(cloth, out->h5, out->file, "first_step", H5T_NATIVE_PETSCINT, &first));

  /* /stats: rows of steps first+1, first+2, ...; those up to the checkpoint stay */
  out->stats      = H5Dopen2(out->file, "stats", H5P_DEFAULT);
  out->stats_type = StatsType();
  OUTCHECK(out->stats, "open /stats");
  out->stats_file_type = H5Dget_type(out->stats);
  space                = H5Dget_space(out->stats);
  H5Sget_simple_extent_dims(space, &nstats, NULL);
  H5Sclose(space);
  PetscCall(PetscMalloc1(nstats + 1, &rowstep));
  stype = H5Tcreate(H5T_COMPOUND, sizeof(int));
  H5Tinsert(stype, "step", 0, H5T_NATIVE_INT);
  read = nstats ? H5Dread(out->stats, stype, H5S_ALL, H5S_ALL, H5P_DEFAULT, rowstep) : 0;
  H5Tclose(stype);
  while (read >= 0 && keep < nstats && rowstep[keep] <= ckpt) keep++;
  last = keep ? rowstep[keep - 1] : (int)first;
  PetscCall(PetscFree(rowstep));
  OUTCHECK(read, "read /stats");
  PetscCheck(last == ckpt, comm, PETSC_ERR_FILE_UNEXPECTED,
             "-hc_output %s: its /stats stop at step %d, before step %" PetscInt_FMT " of the checkpoint: give -hc_output another name", out->h5, last, ckpt);
  out->dirty = PETSC_TRUE;
  if (H5Aexists(out->stats, CLOTH_H5_CHECKSUM) > 0) { /* the rows are checked; those kept go on in the checksum */
    const size_t size = H5Tget_size(out->stats_file_type);
    PetscMPIInt  rank;
    char        *raw;

    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    PetscCall(PetscMalloc1(nstats * size + 1, &raw));
    if (nstats) OUTCHECK(H5Dread(out->stats, out->stats_file_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, raw), "read /stats");
    PetscCall(ClothH5VerifyChecksum(cloth, out->h5, out->stats, "/stats", raw, rank ? 0 : nstats * size));
    PetscCall(ClothH5Checksum(cloth, raw, rank ? 0 : keep * size, &out->stats_crc));
    PetscCall(PetscFree(raw));
    out->stats_checked = PETSC_TRUE;
  }
  OUTCHECK(H5Dset_extent(out->stats, &keep), "shorten /stats");
  if (out->stats_checked) PetscCall(WriteStatsChecksum(cloth));
  out->stats_written = keep;

  /* the output steps: names sort as numbers (six digits) */
  steps = H5Gopen2(out->file, "steps", H5P_DEFAULT);
  OUTCHECK(H5Gget_info(steps, &info), "read /steps");
  for (hsize_t i = 0; i < info.nlinks; i++) {
    char   group[32];
    double t;
    hid_t  g;

    OUTCHECK(H5Lget_name_by_idx(steps, ".", H5_INDEX_NAME, H5_ITER_INC, i, group, sizeof(group), H5P_DEFAULT), "read /steps");
    if (atoi(group) > ckpt) break;
    g = H5Gopen2(steps, group, H5P_DEFAULT);
    PetscCall(ClothH5ReadAttribute(cloth, out->h5, g, "time", H5T_NATIVE_DOUBLE, &t));
    H5Gclose(g);
    PetscCall(AddFrame(out, atoi(group), t));
  }
  /* the steps after the checkpoint are the last names: dropped from the end, the indices before stay */
  for (hsize_t i = info.nlinks; i-- > 0;) {
    char group[32];

    OUTCHECK(H5Lget_name_by_idx(steps, ".", H5_INDEX_NAME, H5_ITER_INC, i, group, sizeof(group), H5P_DEFAULT), "read /steps");
    if (atoi(group) <= ckpt) break;
    OUTCHECK(H5Ldelete(steps, group, H5P_DEFAULT), "drop a step after the checkpoint");
  }
  H5Gclose(steps);
  PetscCall(ClothH5WriteAttribute(cloth, out->h5, out->file, "complete", H5T_NATIVE_INT, &zero));
  PetscCall(ClothH5WriteAttribute(cloth, out->h5, out->file, "steps", H5T_NATIVE_PETSCINT, &cloth->steps));
  if (H5Aexists(out->file, "restarts") > 0) PetscCall(ClothH5ReadAttribute(cloth, out->h5, out->file, "restarts", H5T_NATIVE_PETSCINT, &restarts));
  restarts++;
  PetscCall(ClothH5WriteAttribute(cloth, out->h5, out->file, "restarts", H5T_NATIVE_PETSCINT, &restarts));
  PetscCall(RecordResumed(cloth));
  OUTCHECK(H5Fflush(out->file, H5F_SCOPE_GLOBAL), "flush the file");
  out->dirty = PETSC_FALSE;
  PetscCall(WriteXDMF(cloth));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothOutputOpen(Cloth cloth)
{
  MPI_Comm    comm = PetscObjectComm((PetscObject)cloth);
  hid_t       fapl, fcpl, space, dcpl, group;
  hsize_t     dims = 0, maxdims = H5S_UNLIMITED, chunk = 256; /* rows: each chunk is allocated in a collective call (parallel HDF5), so few of them */
  char       *options, *dot;
  PetscMPIInt size;
  int         zero = 0, value;
  double      dt = cloth->dt, threshold = cloth->split->threshold;

  PetscFunctionBegin;
  PetscCall(ClothPathsCheck(cloth)); /* before anything is created or opened */
  PetscCall(PetscLogEventBegin(CLOTH_Output, cloth, 0, 0, 0));
  PetscCall(PetscNew(&cloth->out));
  PetscCall(PetscStrncpy(cloth->out->h5, cloth->run.output, sizeof(cloth->out->h5)));
  PetscCall(PetscStrncpy(cloth->out->xmf, cloth->run.output, sizeof(cloth->out->xmf)));
  PetscCall(PetscStrrchr(cloth->out->xmf, '/', &dot));
  dot = strrchr(dot, '.');
  if (dot) *dot = 0;
  PetscCall(PetscStrlcat(cloth->out->xmf, ".xmf", sizeof(cloth->out->xmf)));
  if (cloth->run.restart_step >= 0) { /* a restarted run goes on in the file it wrote, when it is there */
    PetscMPIInt rank;
    int         exists = 0;

    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    if (!rank) exists = access(cloth->out->h5, F_OK) == 0;
    PetscCallMPI(MPI_Bcast(&exists, 1, MPI_INT, 0, comm));
    if (exists) {
      PetscCall(OutputReopen(cloth));
      PetscCall(PetscLogEventEnd(CLOTH_Output, cloth, 0, 0, 0));
      PetscFunctionReturn(0);
    }
  }
  fapl             = ClothH5FileAccess(cloth);
  fcpl             = ClothH5FileCreation();
  cloth->out->file = H5Fcreate(cloth->out->h5, H5F_ACC_TRUNC, fcpl, fapl);
  H5Pclose(fcpl);
  cloth->out->dirty = PETSC_TRUE;
  H5Pclose(fapl);
  PetscCheck(cloth->out->file >= 0, comm, PETSC_ERR_FILE_OPEN, "-hc_output %s: cannot create the file (does its directory exist, is it writable?)",
             cloth->out->h5);

  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "complete", H5T_NATIVE_INT, &zero));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "particles", H5T_NATIVE_PETSCINT, &cloth->layout.np_global));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "springs_structural", H5T_NATIVE_PETSCINT, &cloth->layout.counts[CLOTH_STRUCTURAL]));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "springs_shear", H5T_NATIVE_PETSCINT, &cloth->layout.counts[CLOTH_SHEAR]));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "springs_bending", H5T_NATIVE_PETSCINT, &cloth->layout.counts[CLOTH_BENDING]));
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "integrator", ((PetscObject)cloth)->type_name));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "dt", H5T_NATIVE_DOUBLE, &dt));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "hybrid_threshold", H5T_NATIVE_DOUBLE, &threshold));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "steps", H5T_NATIVE_PETSCINT, &cloth->steps));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "output_every", H5T_NATIVE_PETSCINT, &cloth->run.output_every));
  value = size;
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "ranks", H5T_NATIVE_INT, &value));
  PetscCall(OptionsOfCloth(cloth, &options));
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "options", options));
  PetscCall(PetscFree(options));
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "settings", cloth->run.settings));
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "format", OUTPUT_FORMAT));
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "checksum", CLOTH_H5_CHECKSUM));
  {
    const PetscInt first = PetscMax(0, cloth->run.restart_step);

    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "first_step", H5T_NATIVE_PETSCINT, &first));
    PetscCall(RecordResumed(cloth));
  }
  PetscCall(ClothH5WriteStringAttribute(cloth, cloth->out->h5, cloth->out->file, "partition", ClothPartitioners[cloth->layout.partitioner]));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "edge_cut", H5T_NATIVE_PETSCINT, &cloth->layout.edge_cut));
  {
    double imbalance = cloth->layout.load_imbalance;

    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "load_imbalance", H5T_NATIVE_DOUBLE, &imbalance));
  }
  {
    double implicit[2] = {cloth->layout.implicit_imbalance[0], cloth->layout.implicit_imbalance[1]};
    int    weighted    = cloth->layout.weighted;

    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "implicit_imbalance_initial", H5T_NATIVE_DOUBLE, &implicit[0]));
    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "implicit_imbalance", H5T_NATIVE_DOUBLE, &implicit[1]));
    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "partition_weighted", H5T_NATIVE_INT, &weighted));
  }
  {
    double e[2] = {cloth->stats.kinetic_energy, cloth->stats.potential_energy};

    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "initial_kinetic_energy", H5T_NATIVE_DOUBLE, &e[0]));
    PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, cloth->out->file, "initial_potential_energy", H5T_NATIVE_DOUBLE, &e[1]));
  }
  PetscCall(WriteMesh(cloth));

  {
    /* /steps keeps its links in its object header, which HDF5 checksums, however many steps there
       are: past 8 links HDF5 moves them to a fractal heap and a v2 B-tree, and HDF5 1.10 reading a
       damaged one of those aborts the reader (free(): invalid pointer) instead of failing */
    hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);

    H5Pset_link_phase_change(gcpl, 65535, 65534);
    group = H5Gcreate2(cloth->out->file, "steps", H5P_DEFAULT, gcpl, H5P_DEFAULT);
    H5Pclose(gcpl);
  }
  OUTCHECK(group, "create /steps");
  H5Gclose(group);
  group = H5Gcreate2(cloth->out->file, "colliders", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  OUTCHECK(group, "create /colliders");
  PetscCall(ClothEffectsWriteShapes(cloth, WriteShape, &group));
  H5Gclose(group);

  /* /stats: an extendible table of compound rows */
  cloth->out->stats_type      = StatsType();
  cloth->out->stats_file_type = StatsFileType(cloth->out->stats_type);
  space                       = H5Screate_simple(1, &dims, &maxdims);
  dcpl                        = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(dcpl, 1, &chunk);
  cloth->out->stats = H5Dcreate2(cloth->out->file, "stats", cloth->out->stats_file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  OUTCHECK(cloth->out->stats, "create /stats");
  cloth->out->stats_checked = PETSC_TRUE;
  PetscCall(WriteStatsChecksum(cloth)); /* of no rows yet */
  H5Pclose(dcpl);
  H5Sclose(space);
  PetscCall(PetscLogEventEnd(CLOTH_Output, cloth, 0, 0, 0));
  /* the initial state is frame 0 */
  PetscCall(ClothOutputStep(cloth));
  PetscFunctionReturn(0);
}

/* Keep this step's stats row; rows reach the file at the next output step */
PetscErrorCode ClothOutputStats(Cloth cloth)
{
  struct _ClothOutput *out = cloth->out;
  const ClothStats    *s   = &cloth->stats;
  StatsRow            *row;

  PetscFunctionBegin;
  if (out->nrows == out->maxrows) {
    out->maxrows = PetscMax(64, 2 * out->maxrows);
    PetscCall(PetscRealloc(out->maxrows * sizeof(StatsRow), &out->rows));
  }
  row = &out->rows[out->nrows++];
  /* the row goes to the file as it is in memory, padding too: zero it, so the file holds no heap
     contents and two runs' files are equal byte for byte */
  PetscCall(PetscMemzero(row, sizeof(*row)));
  row->step                 = (int)s->step;
  row->time                 = s->time;
  row->kinetic_energy       = s->kinetic_energy;
  row->potential_energy     = s->potential_energy;
  row->implicit_particles   = (int)s->implicit_particles;
  row->subregions           = (int)s->subregions;
  row->largest_subregion    = (int)s->largest_subregion;
  row->crossing_subregions  = (int)s->crossing_subregions;
  row->ksp_iterations       = (int)s->ksp_iterations;
  row->ksp_residual         = s->ksp_residual;
  row->ksp_reason           = (int)s->ksp_reason;
  row->newton_iterations    = (int)s->newton_iterations;
  row->newton_residual      = s->newton_residual;
  row->contacts             = (int)s->contacts;
  row->ksp_fallbacks        = (int)s->ksp_fallbacks;
  row->wall_seconds         = s->wall_seconds;
  row->solver               = (int)s->solver;
  row->solver_estimate      = s->solver_estimate;
  row->implicit_rows_min    = (int)s->implicit_rows_min;
  row->implicit_rows_max    = (int)s->implicit_rows_max;
  row->rebalance_seconds    = s->rebalance_seconds;
  row->subregions_rank_min  = (int)s->subregions_rank_min;
  row->subregions_rank_max  = (int)s->subregions_rank_max;
  row->stiff_subregions     = (int)s->stiff_subregions;
  row->external_work        = s->external_work;
  row->substeps             = (int)s->substeps;
  row->rejected_substeps    = (int)s->rejected_substeps;
  row->integrator_fallbacks = (int)s->integrator_fallbacks;
  row->dt_min               = s->dt_min;
  row->dt_max               = s->dt_max;
  row->error_estimate       = s->error_estimate;
  row->self_contacts        = (int)s->self_contacts;
  row->self_impacts         = (int)s->self_impacts;
  row->self_frozen          = (int)s->self_frozen;
  PetscFunctionReturn(0);
}

static PetscErrorCode FlushStats(Cloth cloth)
{
  struct _ClothOutput *out   = cloth->out;
  hsize_t              start = out->stats_written, count = out->nrows, total = start + count;
  hid_t                fspace, mspace;
  herr_t               err = 0;
  PetscMPIInt          rank;

  PetscFunctionBegin;
  if (!count) PetscFunctionReturn(0);
  PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)cloth), &rank));
  OUTCHECK(H5Dset_extent(out->stats, &total), "extend /stats");
  if (!rank) {
    fspace = H5Dget_space(out->stats);
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, &start, NULL, &count, NULL);
    mspace = H5Screate_simple(1, &count, NULL);
    err    = H5Dwrite(out->stats, out->stats_type, mspace, fspace, H5P_DEFAULT, out->rows);
    H5Sclose(mspace);
    H5Sclose(fspace);
  }
  OUTCHECK(err, "write /stats");
  if (out->stats_checked) {
    PetscCall(StatsChecksum(cloth, out->rows, count));
    PetscCall(WriteStatsChecksum(cloth));
  }
  out->stats_written = total;
  out->nrows         = 0;
  PetscFunctionReturn(0);
}

/* Per particle, in input order, one 1-D dataset each: the rank that owns it, whether it was
   implicit in the step just taken, and its kappa (hybrid; 0 otherwise). Packed three to a block
   so the position scatter to input order serves. */
static PetscErrorCode WriteParticleFields(Cloth cloth, hid_t group)
{
  Vec                packed;
  PetscScalar       *p;
  const PetscScalar *a;
  PetscMPIInt        rank;
  PetscInt           lo, hi;
  hsize_t            dims     = (hsize_t)cloth->layout.np_global, start, count;
  const char        *names[3] = {"rank", "implicit", "kappa"};

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)cloth), &rank));
  PetscCall(VecDuplicate(cloth->F, &packed));
  PetscCall(VecGetArray(packed, &p));
  for (PetscInt l = 0; l < cloth->nlocal; l++) {
    p[3 * l]     = rank;
    p[3 * l + 1] = cloth->split->implicit_particle[l];
    p[3 * l + 2] = cloth->split->kappa[l];
  }
  PetscCall(VecRestoreArray(packed, &p));
  PetscCall(VecScatterBegin(cloth->layout.to_natural, packed, cloth->layout.natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(cloth->layout.to_natural, packed, cloth->layout.natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecDestroy(&packed));
  PetscCall(VecGetOwnershipRange(cloth->layout.natural, &lo, &hi));
  start = lo / 3;
  count = (hi - lo) / 3;
  PetscCall(VecGetArrayRead(cloth->layout.natural, &a));
  for (int c = 0; c < 3; c++) {
    const hid_t type   = c < 2 ? H5T_NATIVE_INT : H5T_NATIVE_DOUBLE;
    hid_t       fspace = H5Screate_simple(1, &dims, NULL), mspace = H5Screate_simple(1, &count, NULL), dset, dxpl;
    void       *buf;

    if (c < 2) {
      int *ib;

      PetscCall(PetscMalloc1(count + 1, &ib));
      for (hsize_t i = 0; i < count; i++) ib[i] = (int)a[3 * i + c];
      buf = ib;
    } else {
      double *db;

      PetscCall(PetscMalloc1(count + 1, &db));
      for (hsize_t i = 0; i < count; i++) db[i] = a[3 * i + c];
      buf = db;
    }
    dset = H5Dcreate2(group, names[c], type, fspace, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    OUTCHECK(dset, "create a step dataset");
    H5Sselect_hyperslab(fspace, H5S_SELECT_SET, &start, NULL, &count, NULL);
    dxpl = H5Pcreate(H5P_DATASET_XFER);
    H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
    OUTCHECK(H5Dwrite(dset, type, mspace, fspace, dxpl, buf), "write a step");
    PetscCall(ClothH5WriteChecksum(cloth, cloth->out->h5, dset, buf, count * H5Tget_size(type)));
    H5Pclose(dxpl);
    H5Dclose(dset);
    H5Sclose(mspace);
    H5Sclose(fspace);
    PetscCall(PetscFree(buf));
  }
  PetscCall(VecRestoreArrayRead(cloth->layout.natural, &a));
  PetscFunctionReturn(0);
}

/* The list of output steps the XDMF file shows */
static PetscErrorCode AddFrame(struct _ClothOutput *out, PetscInt step, PetscReal time)
{
  PetscFunctionBegin;
  if (out->nframes == out->maxframes) {
    out->maxframes = PetscMax(64, 2 * out->maxframes);
    PetscCall(PetscRealloc(out->maxframes * sizeof(PetscInt), &out->frame_step));
    PetscCall(PetscRealloc(out->maxframes * sizeof(PetscReal), &out->frame_time));
  }
  out->frame_step[out->nframes] = step;
  out->frame_time[out->nframes] = time;
  out->nframes++;
  PetscFunctionReturn(0);
}

/* Rank 0 writes it (to a temporary name, then renamed); every rank learns whether that worked */
static PetscErrorCode WriteXDMF(Cloth cloth)
{
  struct _ClothOutput *out = cloth->out;
  char                 tmp[PETSC_MAX_PATH_LEN + 8], *base;
  FILE                *fp;
  PetscMPIInt          rank;
  int                  failed = 0; /* 1: cannot create, 2: cannot write, 3: cannot rename */
  PetscInt             np = cloth->layout.np_global, nq = cloth->layout.nfaces_global, fs = cloth->layout.face_size;
  const char          *topology = fs == 4 ? "Quadrilateral" : "Triangle", *faces = fs == 4 ? "quads" : "triangles";

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_rank(PetscObjectComm((PetscObject)cloth), &rank));
  PetscCall(PetscSNPrintf(tmp, sizeof(tmp), "%s.tmp", out->xmf));
  PetscCall(PetscStrrchr(out->h5, '/', &base)); /* the XDMF file sits beside the HDF5 file */
  fp = rank ? NULL : fopen(tmp, "w");
  if (!rank && !fp) failed = 1;
  if (fp) {
    fprintf(fp, "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n <Domain>\n");
    fprintf(fp, "  <Grid Name=\"cloth\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (PetscInt k = 0; k < out->nframes; k++) {
      const PetscInt s = out->frame_step[k];

      fprintf(fp, "   <Grid Name=\"step%06d\" GridType=\"Uniform\">\n    <Time Value=\"%.17g\"/>\n", (int)s, (double)out->frame_time[k]);
      fprintf(fp, "    <Topology TopologyType=\"%s\" NumberOfElements=\"%d\">\n", topology, (int)nq);
      fprintf(fp, "     <DataItem Dimensions=\"%d %d\" NumberType=\"Int\" Precision=\"%d\" Format=\"HDF\">%s:/mesh/%s</DataItem>\n    </Topology>\n", (int)nq,
              (int)fs, (int)sizeof(PetscInt), base, faces);
      fprintf(fp,
              "    <Geometry GeometryType=\"XYZ\">\n     <DataItem Dimensions=\"%d 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/steps/%06d/position</DataItem>\n    </Geometry>\n",
              (int)np, base, (int)s);
      fprintf(fp,
              "    <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n     <DataItem Dimensions=\"%d 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/steps/%06d/velocity</DataItem>\n    </Attribute>\n",
              (int)np, base, (int)s);
      fprintf(fp,
              "    <Attribute Name=\"implicit\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"%d\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">%s:/steps/%06d/implicit</DataItem>\n    </Attribute>\n",
              (int)np, base, (int)s);
      fprintf(fp,
              "    <Attribute Name=\"rank\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"%d\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">%s:/steps/%06d/rank</DataItem>\n    </Attribute>\n",
              (int)np, base, (int)s);
      fprintf(fp,
              "    <Attribute Name=\"kappa\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"%d\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/steps/%06d/kappa</DataItem>\n    </Attribute>\n",
              (int)np, base, (int)s);
      fprintf(fp,
              "    <Attribute Name=\"mass\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem Dimensions=\"%d\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">%s:/mesh/mass</DataItem>\n    </Attribute>\n   </Grid>\n",
              (int)np, base);
    }
    fprintf(fp, "  </Grid>\n </Domain>\n</Xdmf>\n");
    if (fclose(fp)) failed = 2;
    else if (rename(tmp, out->xmf)) failed = 3;
  }
  PetscCallMPI(MPI_Bcast(&failed, 1, MPI_INT, 0, PetscObjectComm((PetscObject)cloth)));
  PetscCheck(!failed, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_WRITE, "Cannot %s the XDMF file %s%s",
             failed == 1   ? "create"
             : failed == 2 ? "write"
                           : "rename to its place",
             tmp, failed == 2 ? " (disk full?)" : "");
  PetscFunctionReturn(0);
}

/* Positions and velocities of the current step, the stats so far, then flush */
PetscErrorCode ClothOutputStep(Cloth cloth)
{
  struct _ClothOutput *out = cloth->out;
  char                 name[32];
  hid_t                group;
  double               t = cloth->time;

  PetscFunctionBegin;
  if (out->nframes && out->frame_step[out->nframes - 1] == cloth->step) PetscFunctionReturn(0);
  PetscCall(PetscLogEventBegin(CLOTH_Output, cloth, 0, 0, 0));
  out->dirty = PETSC_TRUE;
  PetscCall(PetscSNPrintf(name, sizeof(name), "/steps/%06d", (int)cloth->step));
  group = H5Gcreate2(out->file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  OUTCHECK(group, "create a step group");
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, group, "time", H5T_NATIVE_DOUBLE, &t));
  PetscCall(ClothH5WriteAttribute(cloth, cloth->out->h5, group, "step", H5T_NATIVE_PETSCINT, &cloth->step));
  PetscCall(ClothH5WriteNatural(cloth, cloth->out->h5, group, "position", cloth->X));
  PetscCall(ClothH5WriteNatural(cloth, cloth->out->h5, group, "velocity", cloth->V));
  PetscCall(WriteParticleFields(cloth, group));
  H5Gclose(group);
  PetscCall(FlushStats(cloth));
  OUTCHECK(H5Fflush(out->file, H5F_SCOPE_GLOBAL), "flush the file");
  out->dirty = PETSC_FALSE;
  PetscCall(AddFrame(out, cloth->step, cloth->time));
  PetscCall(WriteXDMF(cloth));
  PetscCall(PetscLogEventEnd(CLOTH_Output, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* The last rows and the mark (a run that ended well), then the file, closed even when they fail */
static PetscErrorCode CloseFile(Cloth cloth, PetscBool complete)
{
  struct _ClothOutput *out  = cloth->out;
  int                  one  = 1;
  PetscErrorCode       ierr = 0;
  herr_t               closed;

  PetscFunctionBegin;
  if (complete) {
    ierr = FlushStats(cloth); /* the steps since the last output step */
    if (!ierr) ierr = ClothH5WriteAttribute(cloth, out->h5, out->file, "complete", H5T_NATIVE_INT, &one);
  }
  if (out->stats > 0) H5Dclose(out->stats);
  if (out->stats_type > 0) H5Tclose(out->stats_type);
  if (out->stats_file_type > 0) H5Tclose(out->stats_file_type);
  out->stats = out->stats_type = out->stats_file_type = 0;
  closed                                              = ClothH5Close(out->file);
  out->file                                           = 0;
  PetscCall(ierr);
  OUTCHECK(closed, "close the file");
  PetscFunctionReturn(0);
}

/* Close the file; mark it complete only when the run ended well. ClothDestroy calls it after a
   failed run or a failed ClothOutputOpen: then the file is left as its last flush wrote it, as a
   killed run leaves it, and the output's memory is freed whatever fails. When a write failed part
   way since that flush, closing the file would write the half-written step into it: it is left
   open, and the error says so (the executable then aborts, as a kill would end it). */
PetscErrorCode ClothOutputClose(Cloth cloth, PetscBool complete)
{
  struct _ClothOutput *out  = cloth->out;
  PetscErrorCode       ierr = 0;
  PetscBool            dirty;
  char                 h5[PETSC_MAX_PATH_LEN];

  PetscFunctionBegin;
  if (!out) PetscFunctionReturn(0);
  dirty = (PetscBool)(out->file > 0 && !complete && out->dirty);
  PetscCall(PetscStrncpy(h5, out->h5, sizeof(h5)));
  if (out->file > 0 && !dirty) ierr = CloseFile(cloth, complete);
  if (!ierr && complete)
    PetscCall(PetscPrintf(PetscObjectComm((PetscObject)cloth), "Wrote %s and %s (%" PetscInt_FMT " frames)\n", out->h5, out->xmf, out->nframes));
  PetscCall(PetscFree(out->rows));
  PetscCall(PetscFree(out->frame_step));
  PetscCall(PetscFree(out->frame_time));
  PetscCall(PetscFree(cloth->out));
  PetscCall(ierr);
  PetscCheck(!dirty, PetscObjectComm((PetscObject)cloth), PETSC_ERR_FILE_WRITE,
             "-hc_output %s: left open as its last output step flushed it (a write failed after that; closing it would write the failed step's part)", h5);
  PetscFunctionReturn(0);
}
