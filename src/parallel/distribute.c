/* Distribution: given the partition (partition.c), the moves from the ranks' blocks of the mesh
   (model/block.c) to the owners, the springs each rank computes, the ghost layout, the map back
   to input order, and the exchanges of ghost values. Every other file sees only local indices
   (owned particles first, then ghosts) and calls ClothGhostUpdate or ClothExchangeLabels.

   No rank holds more than its block and its own particles: a spring's block learns where its ends
   go (a star forest from the ends to the particles' blocks) and sends it to the owners of its ends;
   a face goes to the owners of its corners, a particle to its owner. The springs a rank computes
   are those with at least one owned end, in input order as every block's are. */
#include "parallel.h"

/* What a spring end or a face corner needs of its particle: where it goes */
typedef struct {
  PetscInt global, part;
} EndInfo;

/* A spring on its way to the owner of an end: ends in global indices */
typedef struct {
  PetscInt a, b, family;
} SpringItem;

/* What a rank keeps of a particle it owns or sees as a ghost */
typedef struct {
  PetscReal X[3], mass; /* rest position */
  PetscInt  input, pinned, region;
} ParticleInfo;

/* An owned particle on its way to its owner */
typedef struct {
  ParticleInfo info;
  PetscInt     global;
} ParticleItem;

static PetscErrorCode LocalIndex(Cloth cloth, PetscInt g, PetscInt *l)
{
  PetscFunctionBegin;
  if (g >= cloth->layout.rstart && g < cloth->layout.rstart + cloth->nlocal) *l = g - cloth->layout.rstart;
  else {
    PetscCall(PetscFindInt(g, cloth->nghost, cloth->layout.ghosts, l));
    PetscCheck(*l >= 0, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Particle %" PetscInt_FMT " is neither owned nor a ghost", g);
    *l += cloth->nlocal;
  }
  PetscFunctionReturn(0);
}

/* The springs this rank computes (with an owned end), in input order, and the ghosts: their other
   ends; rest lengths and regions come with the particles (ReceiveParticles) */
static PetscErrorCode ReceiveSprings(Cloth cloth, const EndInfo *end)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  const PetscInt   lo = cloth->layout.rstart, hi = lo + cloth->nlocal;
  SpringItem      *items, *got;
  PetscMPIInt     *dest;
  PetscInt         n = 0, ngot, nghost = 0, cut = 0;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(2 * mesh->ns + 1, &items, 2 * mesh->ns + 1, &dest));
  for (PetscInt k = 0; k < mesh->ns; k++) {
    const EndInfo   *ea = &end[2 * k], *eb = &end[2 * k + 1];
    const SpringItem item = {ea->global, eb->global, mesh->family[k]};

    items[n]  = item;
    dest[n++] = (PetscMPIInt)ea->part;
    if (eb->part != ea->part) {
      items[n]  = item;
      dest[n++] = (PetscMPIInt)eb->part;
      cut++;
    }
  }
  PetscCallMPI(MPIU_Allreduce(&cut, &cloth->layout.edge_cut, 1, MPIU_INT, MPI_SUM, comm));
  PetscCall(ClothExchange(comm, n, dest, sizeof(SpringItem), items, &ngot, &got));
  PetscCall(PetscFree2(items, dest));

  PetscCall(PetscMalloc1(2 * ngot + 1, &cloth->layout.ghosts));
  for (PetscInt k = 0; k < ngot; k++) {
    if (got[k].a < lo || got[k].a >= hi) cloth->layout.ghosts[nghost++] = got[k].a;
    if (got[k].b < lo || got[k].b >= hi) cloth->layout.ghosts[nghost++] = got[k].b;
  }
  PetscCall(PetscSortRemoveDupsInt(&nghost, cloth->layout.ghosts));
  cloth->nghost    = nghost;
  cloth->springs.n = ngot;
  PetscCall(PetscMalloc4(2 * ngot, &cloth->springs.ends, ngot, &cloth->springs.family, ngot, &cloth->springs.rest, ngot, &cloth->springs.region));
  for (PetscInt k = 0; k < ngot; k++) {
    PetscCall(LocalIndex(cloth, got[k].a, &cloth->springs.ends[2 * k]));
    PetscCall(LocalIndex(cloth, got[k].b, &cloth->springs.ends[2 * k + 1]));
    cloth->springs.family[k] = (ClothSpringFamily)got[k].family;
  }
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}

/* The faces with an owned corner (the wind acts on them); their other corners are ghosts, since
   every face's corners are joined by springs */
static PetscErrorCode ReceiveFaces(Cloth cloth, const EndInfo *corner)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  const PetscInt   fs   = mesh->face_size;
  PetscInt        *items, *got, n = 0, ngot;
  PetscMPIInt     *dest;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(fs * fs * mesh->nfaces + 1, &items, fs * mesh->nfaces + 1, &dest)); /* at most a copy per corner */
  for (PetscInt f = 0; f < mesh->nfaces; f++) {
    const EndInfo *c = &corner[fs * f];

    for (PetscInt k = 0; k < fs; k++) {
      PetscBool again = PETSC_FALSE; /* each owner once */

      for (PetscInt m = 0; m < k; m++) again = (PetscBool)(again || c[m].part == c[k].part);
      if (again) continue;
      for (PetscInt m = 0; m < fs; m++) items[fs * n + m] = c[m].global;
      dest[n++] = (PetscMPIInt)c[k].part;
    }
  }
  PetscCall(ClothExchange(comm, n, dest, fs * sizeof(PetscInt), items, &ngot, &got));
  PetscCall(PetscFree2(items, dest));
  cloth->layout.nlfaces = ngot;
  PetscCall(PetscMalloc1(fs * ngot + 1, &cloth->layout.lfaces));
  for (PetscInt k = 0; k < fs * ngot; k++) PetscCall(LocalIndex(cloth, got[k], &cloth->layout.lfaces[k]));
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}

/* The owned particles' input index, mass, pin, region and rest position (rest[], 3 each), then the
   ghosts' from their owners; then the local springs' rest lengths and regions */
static PetscErrorCode ReceiveParticles(Cloth cloth, const PetscInt part[], const PetscInt global[], PetscReal rest[])
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  const PetscInt   nl = cloth->nlocal, ng = cloth->nghost;
  ParticleItem    *items, *got;
  PetscMPIInt     *dest;
  ParticleInfo    *info;
  PetscInt         ngot;

  PetscFunctionBegin;
  PetscCall(PetscMalloc2(mesh->np, &items, mesh->np, &dest));
  for (PetscInt k = 0; k < mesh->np; k++) {
    for (PetscInt c = 0; c < 3; c++) items[k].info.X[c] = mesh->X[3 * k + c];
    items[k].info.mass   = mesh->mass[k];
    items[k].info.input  = mesh->p0 + k;
    items[k].info.pinned = mesh->pinned[k];
    items[k].info.region = mesh->region[k];
    items[k].global      = global[k];
    dest[k]              = (PetscMPIInt)part[k];
  }
  PetscCall(ClothExchange(comm, mesh->np, dest, sizeof(ParticleItem), items, &ngot, &got));
  PetscCall(PetscFree2(items, dest));
  PetscCheck(ngot == nl, PETSC_COMM_SELF, PETSC_ERR_PLIB, "Received %" PetscInt_FMT " particles to own, not %" PetscInt_FMT, ngot, nl);
  PetscCall(PetscMalloc1(nl + ng, &info));
  for (PetscInt k = 0; k < ngot; k++) info[got[k].global - cloth->layout.rstart] = got[k].info;
  PetscCall(PetscFree(got));
  PetscCall(ClothFetch(comm, nl, cloth->layout.np_global, sizeof(ParticleInfo), info, ng, cloth->layout.ghosts, info + nl));
  PetscCall(PetscMalloc3(nl + ng, &cloth->layout.input_of_global, nl + ng, &cloth->mass, nl + ng, &cloth->pinned));
  for (PetscInt l = 0; l < nl + ng; l++) {
    cloth->layout.input_of_global[l] = info[l].input;
    cloth->mass[l]                   = info[l].mass;
    cloth->pinned[l]                 = (PetscBool)info[l].pinned;
  }
  for (PetscInt l = 0; l < nl; l++)
    for (PetscInt c = 0; c < 3; c++) rest[3 * l + c] = info[l].X[c];
  for (PetscInt k = 0; k < cloth->springs.n; k++) {
    const ParticleInfo *a = &info[cloth->springs.ends[2 * k]], *b = &info[cloth->springs.ends[2 * k + 1]];
    const PetscReal     d[3] = {a->X[0] - b->X[0], a->X[1] - b->X[1], a->X[2] - b->X[2]};

    cloth->springs.rest[k]   = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    cloth->springs.region[k] = a->region == b->region ? a->region : 0; /* both ends in it */
  }
  PetscCall(PetscFree(info));
  PetscFunctionReturn(0);
}

/* The rest shape's centroid summed in input order, the blocks one after the other along the ranks:
   the same bits at every rank count */
static PetscErrorCode Centroid(Cloth cloth, PetscReal centroid[3])
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscMPIInt      size, rank;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  centroid[0] = centroid[1] = centroid[2] = 0;
  if (rank) PetscCallMPI(MPI_Recv(centroid, 3, MPIU_REAL, rank - 1, 0, comm, MPI_STATUS_IGNORE));
  for (PetscInt k = 0; k < mesh->np; k++)
    for (PetscInt c = 0; c < 3; c++) centroid[c] += mesh->X[3 * k + c] / mesh->np_global;
  if (rank < size - 1) PetscCallMPI(MPI_Send(centroid, 3, MPIU_REAL, rank + 1, 0, comm));
  PetscCallMPI(MPI_Bcast(centroid, 3, MPIU_REAL, size - 1, comm));
  PetscFunctionReturn(0);
}

/* implicit[]: per particle of this rank's block, 1 where the initial split made it implicit, to
   weigh the partition by (NULL: unweighted; cloth/balance.c) */
PetscErrorCode ClothDistribute(Cloth cloth, const PetscInt implicit[])
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  const PetscInt   np = mesh->np_global, fs = mesh->face_size;
  PetscInt         nl, *part, *global;
  PetscReal       *x, *v, *rest, centroid[3] = {0, 0, 0};
  EndInfo         *info, *end;
  IS               from, to;

  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Distribute, cloth, 0, 0, 0));
  PetscCall(PetscMalloc2(mesh->np, &part, mesh->np, &global));
  PetscCall(PetscLogEventBegin(CLOTH_Partition, cloth, 0, 0, 0));
  PetscCall(ClothPartition(cloth, implicit, part, global, &nl, &cloth->layout.rstart));
  PetscCall(PetscLogEventEnd(CLOTH_Partition, cloth, 0, 0, 0));
  cloth->nlocal = nl;

  /* where the springs' ends and the faces' corners go, from the particles' blocks */
  PetscCall(PetscMalloc1(mesh->np, &info));
  for (PetscInt k = 0; k < mesh->np; k++) {
    info[k].global = global[k];
    info[k].part   = part[k];
  }
  PetscCall(PetscMalloc1(PetscMax(2 * mesh->ns, fs * mesh->nfaces) + 1, &end));
  PetscCall(ClothFetch(comm, mesh->np, np, sizeof(EndInfo), info, 2 * mesh->ns, mesh->ends, end));
  PetscCall(ReceiveSprings(cloth, end));
  PetscCall(ClothFetch(comm, mesh->np, np, sizeof(EndInfo), info, fs * mesh->nfaces, mesh->faces, end));
  PetscCall(ReceiveFaces(cloth, end));
  PetscCall(PetscFree(end));
  PetscCall(PetscFree(info));
  PetscCall(PetscMalloc1(3 * nl, &rest));
  PetscCall(ReceiveParticles(cloth, part, global, rest));
  PetscCall(PetscFree2(part, global));

  /* state vectors */
  PetscCall(VecCreateGhostBlock(comm, 3, 3 * nl, PETSC_DECIDE, cloth->nghost, cloth->layout.ghosts, &cloth->X));
  PetscCall(VecDuplicate(cloth->X, &cloth->V));
  PetscCall(VecDuplicate(cloth->X, &cloth->F));
  PetscCall(VecCreateGhost(comm, nl, PETSC_DECIDE, cloth->nghost, cloth->layout.ghosts, &cloth->layout.label));
  /* whole particles per rank in input order: the blocks */
  PetscCall(VecCreateMPI(comm, 3 * mesh->np, 3 * np, &cloth->layout.natural));
  PetscCall(VecSetBlockSize(cloth->layout.natural, 3));

  /* the map to input order, for output and for every user-facing index */
  {
    PetscInt *gidx;

    PetscCall(PetscMalloc1(nl, &gidx));
    for (PetscInt l = 0; l < nl; l++) gidx[l] = cloth->layout.rstart + l;
    PetscCall(ISCreateBlock(comm, 3, nl, gidx, PETSC_COPY_VALUES, &from));
    PetscCall(ISCreateBlock(comm, 3, nl, cloth->layout.input_of_global, PETSC_COPY_VALUES, &to));
    PetscCall(PetscFree(gidx));
  }
  PetscCall(VecScatterCreate(cloth->X, from, cloth->layout.natural, to, &cloth->layout.to_natural));
  PetscCall(ISDestroy(&from));
  PetscCall(ISDestroy(&to));

  /* initial state: the rest shape, stretched about its centroid by -hc_initial_stretch, at rest */
  PetscCall(Centroid(cloth, centroid));
  PetscCall(VecGetArray(cloth->X, &x));
  for (PetscInt l = 0; l < nl; l++)
    for (PetscInt c = 0; c < 3; c++) x[3 * l + c] = centroid[c] + cloth->shape.initial_stretch * (rest[3 * l + c] - centroid[c]);
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscCall(PetscFree(rest));
  PetscCall(VecGetArray(cloth->V, &v));
  for (PetscInt l = 0; l < nl; l++)
    for (PetscInt c = 0; c < 3; c++) v[3 * l + c] = cloth->pinned[l] ? cloth->pins.velocity[c] : 0;
  PetscCall(VecRestoreArray(cloth->V, &v));
  PetscCall(PetscLogEventEnd(CLOTH_Distribute, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

PetscErrorCode ClothGhostUpdate(Cloth cloth, Vec v)
{
  PetscFunctionBegin;
  PetscCall(PetscLogEventBegin(CLOTH_Ghost, cloth, 0, 0, 0));
  PetscCall(VecGhostUpdateBegin(v, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecGhostUpdateEnd(v, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(PetscLogEventEnd(CLOTH_Ghost, cloth, 0, 0, 0));
  PetscFunctionReturn(0);
}

/* One value per owned particle in, the same values for owned and ghost particles out */
PetscErrorCode ClothExchangeLabels(Cloth cloth, const PetscReal owned[], PetscReal local[])
{
  Vec                lv;
  PetscScalar       *a;
  const PetscScalar *la;

  PetscFunctionBegin;
  PetscCall(VecGetArray(cloth->layout.label, &a));
  for (PetscInt l = 0; l < cloth->nlocal; l++) a[l] = owned[l];
  PetscCall(VecRestoreArray(cloth->layout.label, &a));
  PetscCall(ClothGhostUpdate(cloth, cloth->layout.label));
  PetscCall(VecGhostGetLocalForm(cloth->layout.label, &lv));
  PetscCall(VecGetArrayRead(lv, &la));
  for (PetscInt l = 0; l < cloth->nlocal + cloth->nghost; l++) local[l] = la[l];
  PetscCall(VecRestoreArrayRead(lv, &la));
  PetscCall(VecGhostRestoreLocalForm(cloth->layout.label, &lv));
  PetscFunctionReturn(0);
}

/* Everything ClothDistribute made: the layout, the particles' and springs' arrays, the state */
PetscErrorCode ClothDistributeReset(Cloth cloth)
{
  PetscFunctionBegin;
  PetscCall(PetscFree(cloth->layout.lfaces));
  PetscCall(PetscFree(cloth->layout.ghosts));
  PetscCall(VecDestroy(&cloth->layout.label));
  PetscCall(VecDestroy(&cloth->layout.natural));
  PetscCall(VecScatterDestroy(&cloth->layout.to_natural));
  PetscCall(PetscFree3(cloth->layout.input_of_global, cloth->mass, cloth->pinned));
  PetscCall(PetscFree4(cloth->springs.ends, cloth->springs.family, cloth->springs.rest, cloth->springs.region));
  PetscCall(VecDestroy(&cloth->X));
  PetscCall(VecDestroy(&cloth->V));
  PetscCall(VecDestroy(&cloth->F));
  cloth->nlocal = cloth->nghost = cloth->springs.n = cloth->layout.nlfaces = 0;
  PetscFunctionReturn(0);
}

/* A copy of the owned-order vector v in input order (*natural made here) */
PetscErrorCode ClothToNatural(Cloth cloth, Vec v, Vec *natural)
{
  PetscFunctionBegin;
  PetscCall(VecDuplicate(cloth->layout.natural, natural));
  PetscCall(VecScatterBegin(cloth->layout.to_natural, v, *natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(cloth->layout.to_natural, v, *natural, INSERT_VALUES, SCATTER_FORWARD));
  PetscFunctionReturn(0);
}

/* The input-order vector natural back into v in the current owners' order */
PetscErrorCode ClothFromNatural(Cloth cloth, Vec natural, Vec v)
{
  PetscFunctionBegin;
  PetscCall(VecScatterBegin(cloth->layout.to_natural, natural, v, INSERT_VALUES, SCATTER_REVERSE));
  PetscCall(VecScatterEnd(cloth->layout.to_natural, natural, v, INSERT_VALUES, SCATTER_REVERSE));
  PetscFunctionReturn(0);
}
