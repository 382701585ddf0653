/* Distribution: given the partition (partition.c), the springs each rank computes, the ghost
   layout, the map back to input order, and the exchanges of ghost values. Every other file sees
   only local indices (owned particles first, then ghosts) and calls ClothGhostUpdate or
   ClothExchangeLabels.

   The springs a rank computes are those with at least one owned end. */
#include "parallel.h"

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

PetscErrorCode ClothDistribute(Cloth cloth)
{
  MPI_Comm         comm = PetscObjectComm((PetscObject)cloth);
  const ClothMesh *mesh = &cloth->mesh;
  PetscInt         n, np = mesh->np, nl, *global_of_input, *ends, ns = 0, nghost = 0, *gidx, *nidx;
  PetscReal       *x, *v, centroid[3] = {0, 0, 0};
  IS               from, to;

  PetscFunctionBegin;
  PetscCall(PetscMalloc1(np, &global_of_input));
  PetscCall(ClothPartition(cloth, global_of_input, &n, &cloth->layout.rstart));
  cloth->nlocal = nl = n;

  /* the springs this rank computes, and the ends it does not own */
  PetscCall(PetscMalloc1(2 * mesh->ns, &ends));
  PetscCall(PetscMalloc1(2 * mesh->ns, &cloth->layout.ghosts));
  for (PetscInt s = 0; s < mesh->ns; s++) {
    const PetscInt  a = global_of_input[mesh->ends[2 * s]], b = global_of_input[mesh->ends[2 * s + 1]];
    const PetscBool oa = (PetscBool)(a >= cloth->layout.rstart && a < cloth->layout.rstart + nl),
                    ob = (PetscBool)(b >= cloth->layout.rstart && b < cloth->layout.rstart + nl);

    if (!oa && !ob) continue;
    if (!oa) cloth->layout.ghosts[nghost++] = a;
    if (!ob) cloth->layout.ghosts[nghost++] = b;
    ends[2 * ns]     = s; /* the mesh spring, until local ends are known */
    ends[2 * ns + 1] = 0;
    ns++;
  }
  PetscCall(PetscSortRemoveDupsInt(&nghost, cloth->layout.ghosts));
  cloth->nghost = nghost;

  cloth->springs.n = ns;
  PetscCall(PetscMalloc4(2 * ns, &cloth->springs.ends, ns, &cloth->springs.family, ns, &cloth->springs.rest, ns, &cloth->springs.region));
  for (PetscInt k = 0; k < ns; k++) {
    const PetscInt  s = ends[2 * k], pa = mesh->ends[2 * s], pb = mesh->ends[2 * s + 1];
    const PetscReal d[3] = {mesh->X[3 * pa] - mesh->X[3 * pb], mesh->X[3 * pa + 1] - mesh->X[3 * pb + 1], mesh->X[3 * pa + 2] - mesh->X[3 * pb + 2]};

    PetscCall(LocalIndex(cloth, global_of_input[pa], &cloth->springs.ends[2 * k]));
    PetscCall(LocalIndex(cloth, global_of_input[pb], &cloth->springs.ends[2 * k + 1]));
    cloth->springs.family[k] = mesh->family[s];
    cloth->springs.region[k] = mesh->region[pa] == mesh->region[pb] ? mesh->region[pa] : 0; /* both ends in it */
    cloth->springs.rest[k]   = PetscSqrtReal(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  }
  PetscCall(PetscFree(ends));

  /* the faces with an owned corner (the wind acts on them); their other corners are ghosts,
     since every face's corners are joined by springs */
  cloth->layout.nlfaces = 0;
  PetscCall(PetscMalloc1(mesh->face_size * mesh->nfaces + 1, &cloth->layout.lfaces));
  for (PetscInt f = 0; f < mesh->nfaces; f++) {
    const PetscInt *face  = &mesh->faces[mesh->face_size * f];
    PetscBool       owned = PETSC_FALSE;

    for (PetscInt c = 0; c < mesh->face_size; c++)
      owned = (PetscBool)(owned || (global_of_input[face[c]] >= cloth->layout.rstart && global_of_input[face[c]] < cloth->layout.rstart + nl));
    if (!owned) continue;
    for (PetscInt c = 0; c < mesh->face_size; c++)
      PetscCall(LocalIndex(cloth, global_of_input[face[c]], &cloth->layout.lfaces[mesh->face_size * cloth->layout.nlfaces + c]));
    cloth->layout.nlfaces++;
  }

  /* particle data for owned and ghost particles */
  PetscCall(PetscMalloc3(nl + nghost, &cloth->layout.input_of_global, nl + nghost, &cloth->mass, nl + nghost, &cloth->pinned));
  {
    PetscInt *input_of_any;

    PetscCall(PetscMalloc1(np, &input_of_any));
    for (PetscInt p = 0; p < np; p++) input_of_any[global_of_input[p]] = p;
    for (PetscInt l = 0; l < nl + nghost; l++) {
      const PetscInt g = l < nl ? cloth->layout.rstart + l : cloth->layout.ghosts[l - nl], p = input_of_any[g];

      cloth->layout.input_of_global[l] = p;
      cloth->mass[l]                   = mesh->mass[p];
      cloth->pinned[l]                 = mesh->pinned[p];
    }
    PetscCall(PetscFree(input_of_any));
  }
  PetscCall(PetscFree(global_of_input));

  /* state vectors */
  PetscCall(VecCreateGhostBlock(comm, 3, 3 * nl, PETSC_DECIDE, nghost, cloth->layout.ghosts, &cloth->X));
  PetscCall(VecDuplicate(cloth->X, &cloth->V));
  PetscCall(VecDuplicate(cloth->X, &cloth->F));
  PetscCall(VecCreateGhost(comm, nl, PETSC_DECIDE, nghost, cloth->layout.ghosts, &cloth->layout.label));
  {
    PetscInt nn = PETSC_DECIDE; /* whole particles per rank in input order */

    PetscCall(PetscSplitOwnership(comm, &nn, &np));
    PetscCall(VecCreateMPI(comm, 3 * nn, 3 * np, &cloth->layout.natural));
  }
  PetscCall(VecSetBlockSize(cloth->layout.natural, 3));

  /* the map to input order, for output and for every user-facing index */
  PetscCall(PetscMalloc2(nl, &gidx, nl, &nidx));
  for (PetscInt l = 0; l < nl; l++) {
    gidx[l] = cloth->layout.rstart + l;
    nidx[l] = cloth->layout.input_of_global[l];
  }
  PetscCall(ISCreateBlock(comm, 3, nl, gidx, PETSC_COPY_VALUES, &from));
  PetscCall(ISCreateBlock(comm, 3, nl, nidx, PETSC_COPY_VALUES, &to));
  PetscCall(VecScatterCreate(cloth->X, from, cloth->layout.natural, to, &cloth->layout.to_natural));
  PetscCall(ISDestroy(&from));
  PetscCall(ISDestroy(&to));
  PetscCall(PetscFree2(gidx, nidx));

  /* initial state: the rest shape, stretched about its centroid by -hc_initial_stretch, at rest */
  for (PetscInt p = 0; p < np; p++)
    for (PetscInt c = 0; c < 3; c++) centroid[c] += mesh->X[3 * p + c] / np;
  PetscCall(VecGetArray(cloth->X, &x));
  for (PetscInt l = 0; l < nl; l++)
    for (PetscInt c = 0; c < 3; c++)
      x[3 * l + c] = centroid[c] + cloth->shape.initial_stretch * (mesh->X[3 * cloth->layout.input_of_global[l] + c] - centroid[c]);
  PetscCall(VecRestoreArray(cloth->X, &x));
  PetscCall(VecGetArray(cloth->V, &v));
  for (PetscInt l = 0; l < nl; l++)
    for (PetscInt c = 0; c < 3; c++) v[3 * l + c] = cloth->pinned[l] ? cloth->pins.velocity[c] : 0;
  PetscCall(VecRestoreArray(cloth->V, &v));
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

/* What ClothDistribute made of the layout (input_of_global goes with the particles' arrays) */
PetscErrorCode ClothLayoutDestroy(ClothLayout *layout)
{
  PetscFunctionBegin;
  PetscCall(PetscFree(layout->lfaces));
  PetscCall(PetscFree(layout->ghosts));
  PetscCall(VecDestroy(&layout->label));
  PetscCall(VecDestroy(&layout->natural));
  PetscCall(VecScatterDestroy(&layout->to_natural));
  PetscFunctionReturn(0);
}
