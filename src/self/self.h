/* Self-collision (-hc_effects ...,self; effects/self.c names the effect): inside the step, the
   pairs closer than the thickness at its start repel with their Jacobian in the implicit rows
   (-hc_self_implicit, ClothSelfRepulsionForce); after every step,
   the step's motion from its start x0 to its end x1 is corrected so that no two faces of the
   cloth that share no corner pass through each other (Bridson, Fedkiw and Anderson 2002):
   repulsion with friction between pairs closer than the thickness, then continuous collision
   rounds of inelastic impulses, then, for what is still colliding, the fail-safe that keeps the
   particles involved where the step started.

   A rank checks the pairs whose first member it owns (a vertex, or the lower of two edges), so a
   pair met on two ranks is resolved once; it sees what it needs of the other ranks through a
   halo built every round from the ranks' bounding boxes (world.c). Corrections to particles it
   does not own go to their owners, which apply the average of what they receive (a Jacobi
   iteration), so the result does not depend on the order pairs are met in, nor on the
   partition beyond round-off. */
#ifndef CLOTH_SELF_H
#define CLOTH_SELF_H

#include "clothimpl.h"
#include <petsc/private/hashmapi.h>
#include "ccd.h"
#include "hash.h"

/* A particle a rank sees: owned ones first (slot = local index), then the mesh's ghosts (slot =
   local index), then the halo's */
typedef struct {
  PetscInt  gid; /* global (PETSc) index */
  PetscReal x0[3], x1[3];
  PetscReal invmass; /* 0: pinned, the step prescribes its motion */
} ClothSelfParticle;

typedef struct {
  /* options */
  PetscReal thickness;        /* -hc_self_thickness (m): pairs closer than it are pushed apart */
  PetscReal friction;         /* -hc_self_friction: Coulomb friction between layers */
  PetscInt  rounds;           /* -hc_self_rounds: impulse rounds of the continuous check before the fail-safe */
  PetscInt  repulsion_passes; /* -hc_self_repulsion_passes */
  PetscReal stiffness;        /* -hc_self_stiffness (N/m): the repulsion's spring */
  PetscReal eta;              /* the continuous check's margin: a pair coming this close collides */

  /* the step's start: owned positions (3 each) */
  PetscReal *x0;
  PetscInt   nx0;

  /* what this rank sees in the current round (world.c) */
  PetscInt           np, nowned, nlocal; /* particles: all, owned, owned + ghosts */
  ClothSelfParticle *p;
  PetscInt           ntri, *tri;                 /* triangles: 3 slots each */
  PetscInt           nedge, *edge;               /* edges: 2 slots each, each edge once */
  PetscInt           ntri_local;                 /* the triangles of the rank's own faces, before the halo's */
  void              *local_edges;                /* their edges, sorted (world.c), kept until the partition changes */
  PetscInt           nlocal_edges, edges_nlocal; /* how many, and the owned particles' count they were made with */
  PetscInt           edges_layout;               /* and the partition (its rebalances so far) */
  PetscInt           ncap[3];                    /* capacities of p, tri, edge */
  PetscInt          *owner_of;                   /* per slot: its owner rank */
  PetscInt          *ranges;                     /* the ranks' first global index, size + 1 */
  PetscHMapI         halo;                       /* gid -> slot of the halo's particles */

  /* the response's accumulators, per slot */
  PetscReal *dx;
  PetscInt  *hits;
  PetscBool *frozen;

  ClothSelfHash tri_hash, edge_hash;
  PetscInt     *candidates[2];                 /* the broad phase's pairs: vertex slot and triangle, 2 each; edge and edge, 2 each */
  PetscInt      ncandidate[2], ncandidates[2]; /* their counts, and the arrays' capacities */
  PetscBool     current;                       /* the world and the hashes are of the current end positions */

  /* -hc_self_implicit: the repulsion as a force in the step, from its start (response.c) */
  PetscBool  implicit;         /* -hc_self_implicit */
  PetscBool  force_valid;      /* for the step being taken */
  PetscReal *force, *jacobian; /* per owned particle: 3 and 9 values */
  PetscBool *near;             /* per owned particle: in a pair */
  PetscInt   nforce;           /* the owned particles they are sized for */

  /* this step's counts (all ranks) */
  PetscInt contacts, impacts, frozen_particles, impact_rounds;

  PetscLogEvent event_halo, event_broad, event_narrow, event_response;
} ClothSelf;

/* world.c */
PETSC_INTERN PetscErrorCode ClothSelfWorldBuild(Cloth, ClothSelf *, const PetscReal *, const PetscReal *);
PETSC_INTERN PetscErrorCode ClothSelfWorldDestroy(ClothSelf *);
PETSC_INTERN PetscBool      ClothSelfOwnsEdge(const ClothSelf *, PetscInt);

/* response.c */
PETSC_INTERN PetscErrorCode ClothSelfRespond(Cloth, ClothSelf *);
PETSC_INTERN PetscErrorCode ClothSelfRepulsionForce(Cloth, ClothSelf *);

#endif
