/* The broad phase of self-collision: a uniform-grid spatial hash of axis-aligned boxes, rebuilt
   every step. Integer cells floor(coord / cell) are hashed into a table of a power of two >= 2 n
   buckets, filled by a counting sort; a box goes in every cell it overlaps, except a box spanning
   too many cells, which goes in an oversize list that every query tests. Expected O(n) to build
   and O(1) per query for boxes not much larger than the cell. */
#ifndef CLOTH_SELF_HASH_H
#define CLOTH_SELF_HASH_H

#include <petscsys.h>

/* a box spanning more cells than these (on one axis, or in all) is not entered in the grid */
#define CLOTH_SELF_HASH_MAX_SPAN  64
#define CLOTH_SELF_HASH_MAX_CELLS 4096

typedef struct _ClothSelfHash *ClothSelfHash;

PETSC_INTERN PetscErrorCode ClothSelfHashCreate(ClothSelfHash *);
/* Puts n boxes (6 reals each: lo x, y, z, hi x, y, z) in cells of size `cell`. The hash keeps
   its arrays between builds (grows them, never shrinks per build) so rebuilding every step does
   not allocate after the first steps. A non-finite coordinate, lo > hi or a cell that is not
   positive and finite is refused before anything changes: the last build stays. */
PETSC_INTERN PetscErrorCode ClothSelfHashBuild(ClothSelfHash, PetscInt n, const PetscReal boxes[], PetscReal cell);
/* The boxes (their indices 0..n-1 from the last build) that overlap `box` (closed intervals:
   touching counts), each listed once, in increasing index order (unless ClothSelfHashSetSorted
   says not to). The array is the hash's own,
   valid until the next query or build. A query never allocates. */
PETSC_INTERN PetscErrorCode ClothSelfHashQuery(ClothSelfHash, const PetscReal box[6], PetscInt *count, const PetscInt **items);
/* PETSC_FALSE: queries list their boxes in the order met (deterministic, not increasing) */
PETSC_INTERN PetscErrorCode ClothSelfHashSetSorted(ClothSelfHash, PetscBool);
PETSC_INTERN PetscErrorCode ClothSelfHashDestroy(ClothSelfHash *);
/* statistics of the last build for -log_view-style reporting: cells used (non-empty buckets: cells
   whose hashes collide count once), largest cell's count (the fullest bucket's entries) */
PETSC_INTERN PetscErrorCode ClothSelfHashGetStats(ClothSelfHash, PetscInt *cells, PetscInt *largest);
/* for debugging and the cost test: box-overlap tests the queries did since the last build, and
   the boxes of the last build kept out of the grid (oversize, or beyond its integer range) */
PETSC_INTERN PetscErrorCode ClothSelfHashGetCost(ClothSelfHash, PetscInt64 *tests, PetscInt *oversize);

#endif
