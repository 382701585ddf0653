/* Materials per region. -hc_regions N (at most CLOTH_MAX_REGIONS) names N regions: rectangles of
   the grid, -hc_region<r>_rect i0,i1,j0,j1 (columns i0..i1, rows j0..j1, inclusive), or, with
   -hc_mesh, groups of the mesh file, -hc_region<r>_group NAME (the corners of the faces after a
   `g NAME` line). A later region wins where they overlap. Each has its own spring stiffness and
   damping and a mass scale:
     -hc_region<r>_ks, _kc, _kshear, _kbend, _kd   (default: the cloth's -hc_ks, ...)
     -hc_region<r>_mass_scale                       (default 1: the particle masses times it)
   A spring belongs to a region when both its ends do; otherwise it has the cloth's material. A
   heterogeneous cloth, a heavy stiff hem say, is where the paper's criterion splits the cloth. */
#include "model.h"
#include "parallel/parallel.h"

PetscErrorCode ClothRegionsSetFromOptions(PetscOptionItems *PetscOptionsObject, Cloth cloth)
{
  MPI_Comm comm = PetscObjectComm((PetscObject)cloth);

  PetscFunctionBegin;
  PetscCall(ClothOptionsInt(PetscOptionsObject, comm, "-hc_regions", "Number of grid rectangles with a material of their own", PETSC_MIN_INT,
                            &cloth->mat.nregions, NULL));
  PetscCall(ClothOptionsRequire((PetscBool)(cloth->mat.nregions >= 0 && cloth->mat.nregions <= CLOTH_MAX_REGIONS),
                                "-hc_regions must be 0 to %d, not %" PetscInt_FMT, CLOTH_MAX_REGIONS, cloth->mat.nregions));
  for (PetscInt r = 0; r < PetscMin(PetscMax(cloth->mat.nregions, 0), CLOTH_MAX_REGIONS); r++) {
    ClothRegion *region = &cloth->mat.regions[r];
    char         opt[64], help[128];
    PetscInt     n = 4;
    PetscBool    set;
    const struct {
      const char *suffix, *what;
      PetscReal  *value, base;
      PetscBool   positive;
    } params[] = {
      {"ks",         "structural stretch stiffness (N/m)",     &region->material[CLOTH_STRUCTURAL].k,  cloth->mat.family[CLOTH_STRUCTURAL].k,  PETSC_TRUE },
      {"kc",         "structural compression stiffness (N/m)", &region->material[CLOTH_STRUCTURAL].kc, cloth->mat.family[CLOTH_STRUCTURAL].kc, PETSC_TRUE },
      {"kshear",     "shear stiffness (N/m)",                  &region->material[CLOTH_SHEAR].k,       cloth->mat.family[CLOTH_SHEAR].k,       PETSC_FALSE},
      {"kbend",      "bending stiffness (N/m)",                &region->material[CLOTH_BENDING].k,     cloth->mat.family[CLOTH_BENDING].k,     PETSC_FALSE},
      {"kd",         "damping along its springs (N s/m)",      &region->material[CLOTH_STRUCTURAL].kd, cloth->mat.family[CLOTH_STRUCTURAL].kd, PETSC_FALSE},
      {"mass_scale", "factor on its particles' masses",        &region->mass_scale,                    1.0,                                    PETSC_TRUE }
    };

    if (cloth->shape.mesh_file[0]) {
      PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_region%" PetscInt_FMT "_group", r + 1));
      PetscCall(PetscSNPrintf(help, sizeof(help), "Region %" PetscInt_FMT ": a group (g NAME) of the -hc_mesh file", r + 1));
      PetscCall(ClothOptionsString(PetscOptionsObject, opt, help, region->group, sizeof(region->group), &set));
      PetscCall(ClothOptionsRequire((PetscBool)(set && region->group[0]),
                                    "%s needs the name of a group of -hc_mesh %s (region %" PetscInt_FMT " of -hc_regions %" PetscInt_FMT ")", opt,
                                    cloth->shape.mesh_file, r + 1, cloth->mat.nregions));
    } else {
      PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_region%" PetscInt_FMT "_rect", r + 1));
      PetscCall(PetscSNPrintf(help, sizeof(help), "Region %" PetscInt_FMT ": grid columns i0,i1 and rows j0,j1 (inclusive)", r + 1));
      PetscCall(ClothOptionsIntArray(PetscOptionsObject, opt, help, region->rect, &n, &set));
      PetscCall(ClothOptionsRequire((PetscBool)(set && n == 4), "%s needs 4 values i0,i1,j0,j1 (region %" PetscInt_FMT " of -hc_regions %" PetscInt_FMT ")",
                                    opt, r + 1, cloth->mat.nregions));
      PetscCheck(region->rect[0] >= 0 && region->rect[0] <= region->rect[1] && region->rect[1] < cloth->shape.nx && region->rect[2] >= 0 &&
                   region->rect[2] <= region->rect[3] && region->rect[3] < cloth->shape.ny,
                 comm, PETSC_ERR_USER_INPUT,
                 "%s %" PetscInt_FMT ",%" PetscInt_FMT ",%" PetscInt_FMT ",%" PetscInt_FMT " is not a rectangle of the %" PetscInt_FMT "x%" PetscInt_FMT
                 " grid (0 <= i0 <= i1 < nx, 0 <= j0 <= j1 < ny)",
                 opt, region->rect[0], region->rect[1], region->rect[2], region->rect[3], cloth->shape.nx, cloth->shape.ny);
    }
    for (size_t k = 0; k < PETSC_STATIC_ARRAY_LENGTH(params); k++) {
      *params[k].value = params[k].base;
      PetscCall(PetscSNPrintf(opt, sizeof(opt), "-hc_region%" PetscInt_FMT "_%s", r + 1, params[k].suffix));
      PetscCall(PetscSNPrintf(help, sizeof(help), "Region %" PetscInt_FMT ": %s", r + 1, params[k].what));
      PetscCall(ClothOptionsReal(PetscOptionsObject, comm, opt, help, params[k].positive ? CLOTH_POSITIVE : CLOTH_NONNEGATIVE, params[k].value, NULL));
    }
    region->material[CLOTH_SHEAR].kc   = region->material[CLOTH_SHEAR].k;
    region->material[CLOTH_BENDING].kc = region->material[CLOTH_BENDING].k;
    region->material[CLOTH_SHEAR].kd = region->material[CLOTH_BENDING].kd = region->material[CLOTH_STRUCTURAL].kd;
  }
  PetscFunctionReturn(0);
}

typedef struct {
  PetscInt particle, region;
} RegionItem;

/* Region `region` to every corner of the faces of group g: the faces' block sends the corners to
   their particles' blocks. A particle in the groups of several regions takes the last of them. */
static PetscErrorCode GroupRegion(Cloth cloth, ClothMesh *mesh, PetscInt g, PetscInt region)
{
  MPI_Comm     comm = PetscObjectComm((PetscObject)cloth);
  RegionItem  *send, *got;
  PetscMPIInt *dest, size;
  PetscInt     m = 0, n;

  PetscFunctionBegin;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(PetscMalloc2(mesh->face_size * mesh->nfaces, &send, mesh->face_size * mesh->nfaces, &dest));
  for (PetscInt f = 0; f < mesh->nfaces; f++)
    if (mesh->face_group[f] == g)
      for (PetscInt c = 0; c < mesh->face_size; c++, m++) {
        send[m].particle = mesh->faces[mesh->face_size * f + c];
        send[m].region   = region;
        dest[m]          = ClothBlockOwner(mesh->np_global, size, send[m].particle);
      }
  PetscCall(ClothExchange(comm, m, dest, sizeof(RegionItem), send, &n, &got));
  PetscCall(PetscFree2(send, dest));
  for (PetscInt k = 0; k < n; k++) mesh->region[got[k].particle - mesh->p0] = got[k].region;
  PetscCall(PetscFree(got));
  PetscFunctionReturn(0);
}

/* Each particle's region (0: none) and its mass scaled, on the particles the mesh holds */
PetscErrorCode ClothMeshApplyRegions(Cloth cloth, ClothMesh *mesh)
{
  PetscFunctionBegin;
  PetscCall(PetscFree(mesh->region));
  PetscCall(PetscCalloc1(mesh->np, &mesh->region));
  if (!cloth->mat.nregions) PetscFunctionReturn(0);
  PetscCheck(!cloth->shape.user_mesh || cloth->shape.mesh_file[0], PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
             "-hc_regions: a mesh given through ClothSetParticles has no grid rectangles and no groups");
  for (PetscInt r = 0; r < cloth->mat.nregions; r++) {
    const ClothRegion *region = &cloth->mat.regions[r];

    if (cloth->shape.mesh_file[0]) { /* a mesh file: its faces give the particles' groups (GroupRegion) */
      PetscInt g;

      for (g = 0; g < mesh->ngroups; g++)
        if (!strcmp(mesh->groups[g], region->group)) break;
      PetscCheck(g < mesh->ngroups, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
                 "-hc_region%" PetscInt_FMT "_group %s: -hc_mesh %s has no such group (it has %" PetscInt_FMT ")", r + 1, region->group, cloth->shape.mesh_file,
                 mesh->ngroups);
      PetscCall(GroupRegion(cloth, mesh, g, r + 1));
    } else { /* the grid's block */
      for (PetscInt k = 0; k < mesh->np; k++) {
        const PetscInt i = (mesh->p0 + k) % cloth->shape.nx, j = (mesh->p0 + k) / cloth->shape.nx;

        if (i >= region->rect[0] && i <= region->rect[1] && j >= region->rect[2] && j <= region->rect[3]) mesh->region[k] = r + 1;
      }
    }
  }
  for (PetscInt p = 0; p < mesh->np; p++)
    if (mesh->region[p]) mesh->mass[p] *= cloth->mat.regions[mesh->region[p] - 1].mass_scale;
  PetscFunctionReturn(0);
}
