/* Mesh source: the paper's nx x ny quad grid (Choi-style).

   Particle (i, j), column i and row j (row 0 is the top edge), has input index j nx + i.
   Springs: structural (i,j)-(i+1,j) and (i,j)-(i,j+1); shear, both diagonals of every quad;
   bending, skip-one neighbours (i,j)-(i+2,j) and (i,j)-(i,j+2). Counts: (nx-1)ny + nx(ny-1),
   2(nx-1)(ny-1) and (nx-2)ny + nx(ny-2): 5826 springs for 32x32, 1014 for 16x12. */
#include "model.h"

/* Grid spring s (0 .. nsprings - 1, in the order the header gives) */
static void GridSpring(PetscInt nx, PetscInt ny, PetscInt s, PetscInt *a, PetscInt *b, ClothSpringFamily *fam)
{
  const PetscInt nh = (nx - 1) * ny, nv = nx * (ny - 1), nsh = 2 * (nx - 1) * (ny - 1), nbh = PetscMax(nx - 2, 0) * ny;

  if (s < nh) { /* structural along a row */
    *a   = (s / (nx - 1)) * nx + s % (nx - 1);
    *b   = *a + 1;
    *fam = CLOTH_STRUCTURAL;
  } else if ((s -= nh) < nv) { /* structural along a column */
    *a   = s;
    *b   = s + nx;
    *fam = CLOTH_STRUCTURAL;
  } else if ((s -= nv) < nsh) { /* the two diagonals of quad s / 2 */
    const PetscInt q = (s / 2 / (nx - 1)) * nx + (s / 2) % (nx - 1);

    *a   = s % 2 ? q + 1 : q;
    *b   = s % 2 ? q + nx : q + nx + 1;
    *fam = CLOTH_SHEAR;
  } else if ((s -= nsh) < nbh) { /* bending along a row */
    *a   = (s / (nx - 2)) * nx + s % (nx - 2);
    *b   = *a + 2;
    *fam = CLOTH_BENDING;
  } else { /* bending along a column */
    s -= nbh;
    *a   = s;
    *b   = s + 2 * nx;
    *fam = CLOTH_BENDING;
  }
}

/* This rank's block of the grid (model/block.c): its particles, springs and quads, each found from
   its index, so that no rank builds more than its share */
PetscErrorCode ClothMeshCreateGrid(Cloth cloth, ClothMesh *mesh)
{
  MPI_Comm        comm = PetscObjectComm((PetscObject)cloth);
  const PetscInt  nx = cloth->shape.nx, ny = cloth->shape.ny;
  const PetscReal dx = cloth->shape.width / (nx - 1), dy = cloth->shape.height / (ny - 1);

  PetscFunctionBegin;
  {
    /* Positions carry about 16 digits: a spacing below 1e-10 of the coordinates' size keeps fewer
       than 6 of them (rest lengths off by 2e-6 and more; at 1e-16 every particle of a row has the
       same coordinate and the cloth is a line). Lengths are squared: past 1e100 m they near overflow. */
    const PetscReal *o = cloth->shape.origin, w = cloth->shape.width, h = cloth->shape.height;
    const PetscReal  size   = PetscMax(PetscMax(PetscAbsReal(o[0]), PetscAbsReal(o[0] + w)), PetscMax(PetscAbsReal(o[1]), PetscAbsReal(o[2])) + h),
                    spacing = PetscMin(dx, dy);

    PetscCheck(spacing >= 1e-10 * size, comm, PETSC_ERR_USER_INPUT,
               "-hc_origin %g,%g,%g, -hc_width %g, -hc_height %g: the grid spacing %g m (over -hc_nx %" PetscInt_FMT ", -hc_ny %" PetscInt_FMT
               ") is below 1e-10 of the coordinates' size %g m, which double precision cannot resolve; move the cloth nearer the origin",
               (double)o[0], (double)o[1], (double)o[2], (double)w, (double)h, (double)spacing, nx, ny, (double)size);
    PetscCheck(size <= 1e100, comm, PETSC_ERR_USER_INPUT,
               "-hc_origin %g,%g,%g with -hc_width %g, -hc_height %g puts particles %g m from the origin: squared lengths would overflow (keep the cloth within 1e100 m)",
               (double)o[0], (double)o[1], (double)o[2], (double)w, (double)h, (double)size);
  }
  mesh->np_global     = nx * ny;
  mesh->ns_global     = (nx - 1) * ny + nx * (ny - 1) + 2 * (nx - 1) * (ny - 1) + PetscMax(nx - 2, 0) * ny + nx * PetscMax(ny - 2, 0);
  mesh->nfaces_global = (nx - 1) * (ny - 1);
  mesh->face_size     = 4;
  PetscCall(ClothMeshBlock(comm, mesh->np_global, &mesh->p0, &mesh->np));
  PetscCall(ClothMeshBlock(comm, mesh->ns_global, &mesh->s0, &mesh->ns));
  PetscCall(ClothMeshBlock(comm, mesh->nfaces_global, &mesh->f0, &mesh->nfaces));
  PetscCall(PetscMalloc3(3 * mesh->np, &mesh->X, mesh->np, &mesh->mass, mesh->np, &mesh->pinned));
  PetscCall(PetscMalloc2(2 * mesh->ns, &mesh->ends, mesh->ns, &mesh->family));
  PetscCall(PetscMalloc2(4 * mesh->nfaces, &mesh->faces, mesh->nfaces, &mesh->face_group));
  for (PetscInt k = 0; k < mesh->np; k++) {
    const PetscInt  p = mesh->p0 + k, i = p % nx, j = p / nx;
    /* each particle carries the cloth area nearest to it: a quarter quad per quad it touches */
    const PetscReal share = (i == 0 || i == nx - 1 ? 0.5 : 1.0) * (j == 0 || j == ny - 1 ? 0.5 : 1.0);

    mesh->X[3 * k + 0] = cloth->shape.origin[0] + i * dx;
    if (cloth->shape.horizontal) {
      mesh->X[3 * k + 1] = cloth->shape.origin[1] + j * dy;
      mesh->X[3 * k + 2] = cloth->shape.origin[2];
    } else {
      mesh->X[3 * k + 1] = cloth->shape.origin[1];
      mesh->X[3 * k + 2] = cloth->shape.origin[2] - j * dy;
    }
    mesh->mass[k]   = cloth->shape.particle_mass > 0 ? cloth->shape.particle_mass : cloth->shape.density * dx * dy * share;
    mesh->pinned[k] = PETSC_FALSE;
  }
  for (PetscInt k = 0; k < mesh->ns; k++) GridSpring(nx, ny, mesh->s0 + k, &mesh->ends[2 * k], &mesh->ends[2 * k + 1], &mesh->family[k]);
  for (PetscInt k = 0; k < mesh->nfaces; k++) {
    const PetscInt f = mesh->f0 + k, q = (f / (nx - 1)) * nx + f % (nx - 1);
    PetscInt      *quad = &mesh->faces[4 * k];

    quad[0]             = q;
    quad[1]             = q + 1;
    quad[2]             = q + nx + 1;
    quad[3]             = q + nx;
    mesh->face_group[k] = -1;
  }
  PetscFunctionReturn(0);
}

/* Pins by name (corners and edges of the grid) from -hc_pins, and by input index from
   -hc_pin_indices, on the particles the mesh holds (a block or the whole) */
PetscErrorCode ClothMeshApplyPins(Cloth cloth, ClothMesh *mesh)
{
  const PetscInt nx = cloth->shape.nx, ny = cloth->shape.ny;
  char           names[sizeof(cloth->pins.names)], *tok, *save = NULL; /* a copy on the stack: a rejected name leaves nothing allocated */
  const struct {
    const char *name;
    PetscInt    i0, i1, j0, j1;
  } pins[] = {
    {"none",         0,  -2, 0,  -2}, /* an empty rectangle */
    {"top_left",     0,  0,  0,  0 },
    {"top_right",    -1, -1, 0,  0 },
    {"bottom_left",  0,  0,  -1, -1},
    {"bottom_right", -1, -1, -1, -1},
    {"top",          0,  -1, 0,  0 },
    {"bottom",       0,  -1, -1, -1},
    {"left",         0,  0,  0,  -1},
    {"right",        -1, -1, 0,  -1}
  };

  PetscFunctionBegin;
  PetscCall(PetscStrncpy(names, cloth->pins.names, sizeof(names)));
  for (tok = strtok_r(names, ", ", &save); tok; tok = strtok_r(NULL, ", ", &save)) {
    PetscBool match = PETSC_FALSE;
    PetscInt  k;

    PetscCheck((!cloth->shape.user_mesh && !cloth->shape.mesh_file[0]) || !strcmp(tok, "none"), PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
               "-hc_pins %s: named pins need the grid mesh; use -hc_pin_indices with a given mesh or -hc_mesh", tok);
    for (k = 0; k < (PetscInt)PETSC_STATIC_ARRAY_LENGTH(pins) && !match; k++) PetscCall(PetscStrcmp(tok, pins[k].name, &match));
    PetscCheck(match, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
               "-hc_pins: unknown pin name '%s'; use top_left, top_right, bottom_left, bottom_right, top, bottom, left, right or none", tok);
    k--;
    /* the rectangle of grid nodes the name pins; -1 stands for the last column or row */
    const PetscInt i0 = pins[k].i0 == -1 ? nx - 1 : pins[k].i0, i1 = pins[k].i1 == -1 ? nx - 1 : pins[k].i1;
    const PetscInt j0 = pins[k].j0 == -1 ? ny - 1 : pins[k].j0, j1 = pins[k].j1 == -1 ? ny - 1 : pins[k].j1;
    for (PetscInt k = 0; k < mesh->np; k++) {
      const PetscInt i = (mesh->p0 + k) % nx, j = (mesh->p0 + k) / nx;

      if (i >= i0 && i <= i1 && j >= j0 && j <= j1) mesh->pinned[k] = PETSC_TRUE;
    }
  }
  for (PetscInt p = 0; p < cloth->pins.n; p++) {
    const PetscInt q = cloth->pins.indices[p];

    PetscCheck(q >= 0 && q < mesh->np_global, PetscObjectComm((PetscObject)cloth), PETSC_ERR_USER_INPUT,
               "-hc_pin_indices: particle %" PetscInt_FMT " is outside the cloth (0 to %" PetscInt_FMT ")", q, mesh->np_global - 1);
    if (q >= mesh->p0 && q < mesh->p0 + mesh->np) mesh->pinned[q - mesh->p0] = PETSC_TRUE;
  }
  PetscFunctionReturn(0);
}
