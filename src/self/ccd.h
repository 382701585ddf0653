/* Continuous collision kernels for self-collision (issue 18): the closest points of a vertex and a
   triangle or of two edges at one instant, and the earliest time in a step at which such a pair,
   its four points moving on straight lines, comes within a margin eta while approaching (ccd.c) */
#ifndef CLOTH_SELF_CCD_H
#define CLOTH_SELF_CCD_H

#include <petscsys.h>

/* A contact between a vertex and a triangle (VF) or two edges (EE) found by the kernels below.
   The four points are, for VF, the vertex p then the triangle's corners a, b, c; for EE, the first
   edge's ends p0, p1 then the second's q0, q1. The relative position is r = sum_k w[k] x_k:
   VF w = (1, -b0, -b1, -b2) with (b0, b1, b2) the barycentric coordinates of the point of the
   triangle closest to p (p minus its closest point); EE w = (1 - s, s, -(1 - u), -u) with s, u
   the parameters of the closest points on the two segments. */
typedef struct {
  PetscReal t; /* the time of the contact, as a fraction of the step in [0, 1] */
  PetscReal d; /* the distance |r| at t */
  PetscReal w[4];
  PetscReal n[3]; /* unit normal to push along: r / |r| when |r| is not tiny, else the
                     triangle's normal (VF) or the edges' cross product (EE) at t, always
                     oriented so that n . r0 >= 0 where r0 = sum w[k] x0_k is the relative
                     position at the step's START (the side the pair came from) */
} ClothSelfContact;

/* Closest distance at one instant (x: 4 points, 3 coordinates each): fills w and n as above
   (n oriented by r itself, or by the plane's normal when |r| is ~0) and returns the distance */
PETSC_INTERN PetscReal ClothSelfVertexFaceDistance(const PetscReal x[4][3], PetscReal w[4], PetscReal n[3]);
PETSC_INTERN PetscReal ClothSelfEdgeEdgeDistance(const PetscReal x[4][3], PetscReal w[4], PetscReal n[3]);

/* Continuous tests: the four points move on straight lines from x0 to x1 over the step. Returns
   PETSC_TRUE, and the EARLIEST contact in *c, when at some t in [0, 1] the pair comes within eta
   of each other while approaching; PETSC_FALSE when it never does. */
PETSC_INTERN PetscBool ClothSelfVertexFaceCCD(const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal eta, ClothSelfContact *c);
PETSC_INTERN PetscBool ClothSelfEdgeEdgeCCD(const PetscReal x0[4][3], const PetscReal x1[4][3], PetscReal eta, ClothSelfContact *c);

#endif
