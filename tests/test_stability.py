"""Hard cases stay numerically stable (issue 4, parts 1 and 3), at 1 and 2 ranks.

Each case of CASES states what it is and its pass criterion; `evaluate` measures a run (through
hycloth.stability, with which scripts/stability_map.py makes docs/stability.md from the same
cases) and checks it.

For `implicit` and `hybrid` ("stable"): the run completes every step with no failed solve;
positions, velocities and energies stay finite; the total energy E = kinetic + elastic + gravity
potential (every step, from /stats) never exceeds its bound; the largest structural strain
(length / rest length, every output frame, from /mesh and the positions) stays below the case's
bound; no free particle is ever inside a collider beyond its thickness. The energy bounds:
- closed: no external force does work (gravity is in E; fixed pins and static colliders do
  none; damping, drag and inelastic contact only take energy out): E(t) <= E(0) + tol S;
- pin frame: pins moving at a constant velocity u do work, but the step is Galilean invariant
  (spring forces and damping depend on relative positions and velocities, the pins' velocity
  enters only through them), so in the frame moving with the pins the scene is closed:
  E'(t) = sum 1/2 m |v - u|^2 + elastic + gravity potential of x - u t <= E'(0) + tol S;
- wind: the wind's power on a triangle is F.v_mean = c A (n.w - n.v)(n.v) <= c A (n.w)^2 / 4,
  so its work up to step n is at most W(n) = sum_k h c A_k |w(t_k)|^2 / 4 (A_k the cloth's
  area at step k, w gusting): E(t) <= E(0) + W(t) + tol S.
S is the cloth's energy scale (initial kinetic + elastic energy + m_total |g| L, as the blow-up
detection's), tol = ENERGY_TOL. A strain bound "energy" is the one the energy bound implies: a
structural spring holds 1/2 k_s (l - L)^2 <= the elastic energy <= budget - kinetic - gravity
potential (all measured at that frame), so l / L <= 1 + sqrt(2 (budget - K - G) / k_s) / L.

The hybrid solves with CG (`-ksp_type cg`: the hybrid's SOR then sweeps symmetrically); with its
default Richardson + SOR (omega 1, at most 2000 sweeps) the stiff cases cannot converge to rtol
1e-6 (test_default_sor_*). "blow-up" (explicit, rk4 at steps where they cannot be stable): the
run stops with a non-zero exit and a message naming the step and the particle, and its output
file opens, holds only finite frames from before that step and says complete = 0."""
import dataclasses
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import hycloth
import numpy as np
import pytest
from hycloth import intersections, runs, stability

from conftest import TIMEOUT, petsc_error_message

H = 1 / 30
ENERGY_TOL = {"implicit": 1e-6, "hybrid": 1e-6, "hybrid-sor": 1e-6, "hybrid-default": 1e-6, "implicit-paper": 1e-6, "hybrid-paper": 1e-6, "implicit-project": 1e-6, "hybrid-project": 1e-6, "hybrid-sor-warn": 1e-6, "explicit-safe": 1e-3}
DRIVER = Path(__file__).resolve().parent / "stability_driver.py"

# the paper's single linearisation: the default iterates it (Newton on backward Euler, src/integrators/newton.c)
# in the steps where it gains energy, those that move the cloth by about its spacing (finding 5)
PAPER = ["-hc_newton_its", 1]
INTEGRATOR_ARGS = {
    "implicit": ["-hc_integrator", "implicit"],
    "hybrid": ["-hc_integrator", "hybrid"] + stability.HYBRID_CG,
    "hybrid-default": ["-hc_integrator", "hybrid"],  # the solver policy (-hc_solver auto)
    "hybrid-sor": ["-hc_integrator", "hybrid", "-hc_solver", "ksp"],  # the paper's SOR every step, the CG fallback
    "hybrid-sor-alone": ["-hc_integrator", "hybrid", "-hc_solver", "ksp", "-hc_ksp_fallback", "none"],
    "hybrid-sor-warn": ["-hc_integrator", "hybrid", "-hc_solver", "ksp", "-hc_ksp_fallback", "none", "-hc_ksp_fail", "warn"],
    "implicit-paper": ["-hc_integrator", "implicit"] + PAPER,
    "hybrid-paper": ["-hc_integrator", "hybrid"] + stability.HYBRID_CG + PAPER,
    "implicit-project": ["-hc_integrator", "implicit", "-hc_contact", "project"],
    "hybrid-project": ["-hc_integrator", "hybrid", "-hc_contact", "project"] + stability.HYBRID_CG,
    "explicit": ["-hc_integrator", "explicit"],
    "explicit-safe": ["-hc_integrator", "explicit"],
    "rk4": ["-hc_integrator", "rk4"],
}
EXPECTATIONS = {"stable": "stable, bounds hold", "blow-up": "blow-up detected loudly", "solve fails": "solve fails loudly",
                "bounded": "bounded (energy bound: a finding)"}
# "bounded", for a case past what the method guarantees (its description says why): it completes
# every step, so the blow-up detection found its kinetic energy below 10 S and its total energy at most 1 S above
# the initial energy and the work done on the cloth after each one; it stays
# finite, never enters a collider, and its strain stays below BOUNDED_STRAIN. Its energy bound is
# not asserted: how far it is exceeded is measured (docs/stability.md)
BOUNDED_STRAIN = 10.0


def stiff(factor):
    return ["-hc_ks", 25 * factor, "-hc_kc", 250 * factor, "-hc_kshear", 10 * factor, "-hc_kbend", 0.5 * factor]


def plane_clearance(point, normal, thickness):
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    return lambda x: (x - point) @ n - thickness


def sphere_clearance(center, radius, thickness):
    return lambda x: np.linalg.norm(x - np.asarray(center), axis=1) - radius - thickness


def box_clearance(lo, hi, thickness):
    lo, hi = np.asarray(lo) - thickness, np.asarray(hi) + thickness

    def clearance(x):
        outside = np.maximum(lo - x, x - hi)  # per axis: > 0 beyond that face
        inside = np.all(outside < 0, axis=1)
        return np.where(inside, outside.max(axis=1), np.linalg.norm(np.maximum(outside, 0), axis=1))
    return clearance


def folded_obj(path, n=6, gap=0.0):
    """A 1 m square of n x n vertices folded in half along its top row: the second layer lies
    `gap` (m) behind the first (only the fold row is shared). With gap 0 its vertices are exactly
    on the first's; with a small gap the bending springs across the fold are that short."""
    lines, index = [], {}
    for layer in (0, 1):
        for j in range(n):
            for i in range(n):
                if layer and j == 0:
                    index[layer, i, j] = index[0, i, 0]
                    continue
                lines.append(f"v {i / (n - 1):.17g} {gap if layer else 0:.17g} {-j / (n - 1):.17g}")
                index[layer, i, j] = len(lines)
    for layer in (0, 1):
        for j in range(n - 1):
            for i in range(n - 1):
                quad = [index[layer, i, j], index[layer, i + 1, j], index[layer, i + 1, j + 1], index[layer, i, j + 1]]
                lines.append("f " + " ".join(map(str, quad if layer == 0 else quad[::-1])))
    path.write_text("\n".join(lines) + "\n")
    return ["-hc_mesh", path, "-hc_pin_indices", f"0,{n - 1}"]


@dataclass
class Case:
    name: str
    what: str
    criterion: str
    args: list
    integrators: dict              # integrator -> "stable" | "blow-up" | "solve fails" | "bounded"
    energy: str = "closed"         # closed | pin frame | wind
    strain: object = 2.0           # a bound on length / rest length, or "energy"
    clearance: object = None       # x -> signed clearance to the collider (>= 0 outside)
    python_state: dict = None      # an initial state set from Python (tests/stability_driver.py)
    mesh: object = None            # workdir -> the -hc_mesh arguments
    safe_dt: float = None          # explicit-safe: a step where kappa <= 0.2 everywhere, for safe_steps
    safe_steps: int = None
    extra: object = None           # measurement -> list of failures

    def expectation(self, integrator):
        return EXPECTATIONS[self.integrators[integrator]]


def drape(nx=10):
    return ["-hc_nx", nx, "-hc_ny", nx, "-hc_dt", H, "-hc_steps", 60, "-hc_output_every", 5]


FREE = ["-hc_effects", "none", "-hc_pins", "none"]
# kappa <= 0.2 at a 10x10 corner (m = 6.17e-4 kg) with k_c = 250 (the stiffest the criterion can see) and k_d = 0.005
SAFE_DT = 6.8e-4
LIGHT_COLUMNS = ["-hc_regions", 4] + [a for r, i in enumerate((1, 4, 7, 10), start=1)
                                      for a in (f"-hc_region{r}_rect", f"{i},{i},0,11", f"-hc_region{r}_mass_scale", 1e-4)]
WIND = ["-hc_effects", "gravity,wind", "-hc_pins", "left", "-hc_wind_velocity", "0,20,0", "-hc_wind_coefficient", 2,
        "-hc_wind_gust_amplitude", 1, "-hc_wind_gust_frequency", 2]
PIN_VELOCITY = (10.0, 0.0, 5.0)
FAST = ["-hc_effects", "gravity,plane", "-hc_gravity", "0,0,-100", "-hc_pins", "none", "-hc_orientation", "horizontal",
        "-hc_plane_point", "0,0,-0.5", "-hc_plane_normal", "0.3,0,1"]
SPHERE = ["-hc_effects", "gravity,sphere,plane", "-hc_pins", "none", "-hc_orientation", "horizontal", "-hc_origin", "0,-0.5,0",
          "-hc_sphere_center", "0.5,0,-0.5", "-hc_sphere_radius", 0.25, "-hc_plane_point", "0,0,-1"]
BOX = ["-hc_effects", "gravity,box,plane", "-hc_gravity", "0,0,-100", "-hc_pins", "none", "-hc_orientation", "horizontal",
       "-hc_box_min", "0.25,0.25,-1", "-hc_box_max", "0.75,0.75,-0.5", "-hc_plane_point", "0,0,-1.2"]


def sphere_and_floor(x):
    return np.minimum(sphere_clearance((0.5, 0, -0.5), 0.25, 0.005)(x), plane_clearance((0, 0, -1), (0, 0, 1), 0.005)(x))


def box_and_floor(x):
    return np.minimum(box_clearance((0.25, 0.25, -1), (0.75, 0.75, -0.5), 0.005)(x), plane_clearance((0, 0, -1.2), (0, 0, 1), 0.005)(x))


FOLD_GAP = 1e-7


def short_springs_stay_short(m):
    """The folded layers hang together: the springs across the fold, 1e-7 m at rest, stay shorter
    than 1 mm (a hundredth of the spacing)."""
    short = m.data["rest"] < 10 * FOLD_GAP
    longest = max(float(np.max(np.linalg.norm(x[m.data["springs"][short, 0]] - x[m.data["springs"][short, 1]], axis=1)))
                  for _, _, x, _ in m.frames)
    return [] if short.any() and longest < 1e-3 else [f"{short.sum()} springs of 1e-7 m at rest, the longest now {longest:.3g} m"]


def comes_to_rest(m):
    """Second half of the run (steps 5000 to 10000): no creeping energy, no drift, at rest."""
    e, scale = m.energy, m.energy_scale
    creep = float(np.max(e[4999:] - e[4999]))
    frames = {k: x for k, _, x, _ in m.frames}
    drift = float(np.max(np.abs(frames[10000] - frames[5000])))
    kinetic = float(m.data["stats"]["kinetic_energy"][-1])
    failures = []
    if creep > 1e-10 * scale:
        failures.append(f"energy crept up by {creep:.3g} J after step 5000")
    if drift > 1e-9:
        failures.append(f"drifted {drift:.3g} m from step 5000 to 10000")
    if kinetic > 1e-12 * scale:
        failures.append(f"kinetic energy {kinetic:.3g} J at the end")
    return failures


# a free cloth dropped across a bar (a box 10 cm wide: the bar of meshes/fold.yaml is 2 cm, which a
# step of 1/30 s falls through) with self-collision: its halves swing under the bar onto each other
SELF_BAR = ((0.45, -0.25, -0.1), (0.55, 1.25, 0.0))
SELF_FOLD = ["-hc_nx", 16, "-hc_ny", 16, "-hc_orientation", "horizontal", "-hc_origin", "0,0,0.1", "-hc_pins", "none",
             "-hc_ks", 50, "-hc_kc", 500, "-hc_kshear", 5, "-hc_kbend", 0.05, "-hc_kd", 0.001, "-hc_effects", "gravity,box,self",
             "-hc_box_min", ",".join(map(str, SELF_BAR[0])), "-hc_box_max", ",".join(map(str, SELF_BAR[1])), "-hc_box_friction", 0.9]


def no_faces_cross(m):
    """No two faces sharing no corner cross in any output frame (the exact check of hycloth.intersections)."""
    faces = m.data["mesh"]["faces"]
    pairs = intersections.candidate_pairs(intersections.triangles(faces)[0])
    crossing = {k: len(intersections.crossings(x, faces, pairs)) for k, _, x, _ in m.frames}
    crossing = {k: n for k, n in crossing.items() if n}
    return [f"faces cross at steps {crossing}"] if crossing else []


CASES = [
    *[Case(f"stiff_{factor:.0e}".replace("e+0", "e"), f"The 10x10 drape (hanging from its top corners) with every stiffness {factor:.0e} times the default (k_s = {25 * factor:.3g} N/m), 2 s at h = 1/30 s.".replace("e+0", "e"),
           "stable; strain <= 1.01 (the default drape reaches 1.34; a cloth 100 times stiffer or more stretches 100 times less).",
           # the hybrid's default solver too (at 1e2 in test_default_sor_falls_back_to_cg_on_stiff_springs)
           drape() + stiff(factor), {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up", "rk4": "blow-up",
                                     **({} if factor == 1e2 else {"hybrid-sor": "stable"})}, strain=1.01)
      for factor in (1e2, 1e4, 1e6)],
    Case("mass_ratio_1e4", "A 12x12 drape whose columns 1, 4, 7 and 10 are 1e4 times lighter than their neighbours (-hc_regions, mass_scale 1e-4), 2 s at h = 1/30 s.",
         "stable; strain <= 2.", drape(12) + LIGHT_COLUMNS, {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up"}),
    Case("stretched_3x", "A free 10x10 cloth without gravity released from 3 times its rest size (-hc_initial_stretch 3), 2 s at h = 1/30 s; explicit also at h = 6.8e-4 s, where kappa <= 0.2 everywhere even with k_c.",
         "stable (explicit-safe with tol 1e-3: symplectic Euler's energy oscillates); strain within the energy bound.",
         drape() + FREE + ["-hc_initial_stretch", 3], {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up", "explicit-safe": "stable"},
         strain="energy", safe_dt=SAFE_DT, safe_steps=3000),
    Case("crumpled_1e-3", "The same free cloth crumpled to 1e-3 of its size: neighbours 0.1 mm apart, every spring compressed (-hc_initial_stretch 1e-3).",
         "stable (explicit-safe with tol 1e-3); strain within the energy bound.",
         drape() + FREE + ["-hc_initial_stretch", 1e-3], {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up", "explicit-safe": "stable"},
         strain="energy", safe_dt=SAFE_DT, safe_steps=3000),
    Case("random_velocity", "A free 10x10 cloth without gravity whose particles start at random velocities of up to 5 m/s per component (set from Python: tests/stability_driver.py), 2 s at h = 1e-2 s: neighbours move up to 10 cm apart per step, about the spacing (11 cm).",
         "stable, E(0) from the state set; strain within the energy bound.",
         drape() + FREE + ["-hc_dt", 1e-2, "-hc_steps", 200, "-hc_output_every", 10], {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up"},
         strain="energy", python_state={"state": "random_velocity", "amplitude": 5.0}),
    Case("random_velocity_h30", "The same at h = 1/30 s: neighbours move up to 3 spacings apart per step. The step is linearised at its start, where a spring at its rest length has no stiffness across it, so it cannot see the stretch sqrt(L^2 + d^2) - L of ends moved d across it: the first step gains energy (finding 5).",
         "stable on the defaults (the step iterated where it gains energy), E(0) from the state set, strain within the energy bound; with the paper's single linearisation (-hc_newton_its 1) the total-energy check stops it.",
         drape() + FREE, {"implicit": "stable", "hybrid": "stable", "implicit-paper": "blow-up", "hybrid-paper": "blow-up"},
         strain="energy", python_state={"state": "random_velocity", "amplitude": 5.0}),
    Case("degenerate_1e-13", "The drape shrunk to 1e-13 of its size (-hc_initial_stretch 1e-13): every spring shorter than 1e-12 of its rest length, so without direction, force or Jacobian, until gravity pulls the free particles off the pins.",
         "stable; strain within the energy bound (the springs' initial energy is released).",
         drape() + ["-hc_initial_stretch", 1e-13], {"implicit": "stable", "hybrid": "stable"}, strain="energy"),
    Case("coincident", "Every particle of the drape but its two pins put at one point (from Python): every spring between them has length exactly 0.",
         "stable, E(0) from the state set; strain within the energy bound.",
         drape(), {"implicit": "stable", "hybrid": "stable"}, strain="energy", python_state={"state": "coincident"}),
    Case("folded_mesh", "An OBJ square of 6x6 vertices folded in half onto itself with a gap of 1e-7 m (folded_obj): 30 vertices 1e-7 m from others (accepted: the merge tolerance is 1.4e-9 m here; exactly coincident ones are rejected even at -hc_mesh_merge_tolerance 0, test_coincident_vertices_are_rejected), the bending springs across the fold 1e-7 m long at rest, 2e-6 of the spacing; hanging from the fold's ends, 2 s at h = 1/30 s.",
         "stable; strain <= 2; the springs across the fold stay shorter than 1 mm.",
         ["-hc_dt", H, "-hc_steps", 60, "-hc_output_every", 5],
         {"implicit": "stable", "hybrid": "stable"}, mesh=lambda work: folded_obj(work / "folded.obj", gap=FOLD_GAP), extra=short_springs_stay_short),
    Case("wind_gusts", "A 10x10 flag held along its left edge in a 20 m/s wind gusting from 0 to 40 m/s at 2 Hz, coefficient 2 (four times the default), 1 s at h = 1e-2 s.",
         "stable with the wind bound; strain within the energy bound.",
         drape() + WIND + ["-hc_dt", 1e-2, "-hc_steps", 100, "-hc_output_every", 1], {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up"},
         energy="wind", strain="energy"),
    Case("wind_gusts_h30", "The same at h = 1/30 s: the wind's first steps push the flat flag 10 cm and more across its own springs in a step, which the linearised step cannot see (finding 5).",
         "stable with the wind bound on the defaults (the step iterated where it gains energy), strain within the energy bound; with the paper's single linearisation (-hc_newton_its 1) the total-energy check stops it.",
         drape() + WIND + ["-hc_output_every", 1], {"implicit": "stable", "hybrid": "stable", "implicit-paper": "blow-up", "hybrid-paper": "blow-up"},
         energy="wind", strain="energy"),
    Case("fast_pins", "The drape pulled by its pins at (10, 0, 5) m/s (-hc_pin_velocity), 2 s at h = 1/30 s: the pins travel 22 m.",
         "stable in the pins' frame; strain within the energy bound (in that frame).",
         drape() + ["-hc_pin_velocity", ",".join(map(str, PIN_VELOCITY)), "-hc_output_every", 1],
         {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up"}, energy="pin frame", strain="energy"),
    Case("fast_pins_h100", "The same at h = 1e-2 s: the pins move 11 cm, the spacing, across their column springs in the first step, which the linearised step cannot see (finding 5); at 1/30 s its stronger numerical damping hides it, at 3e-3 s and below the step is small enough.",
         "stable in the pins' frame on the defaults (the step iterated where it gains energy), strain within the energy bound (in that frame); bounded with the paper's single linearisation (-hc_newton_its 1), whose gain is below the total-energy check's 1 S.",
         drape() + ["-hc_pin_velocity", ",".join(map(str, PIN_VELOCITY)), "-hc_dt", 1e-2, "-hc_steps", 100, "-hc_output_every", 1],
         {"implicit": "stable", "hybrid": "stable", "implicit-paper": "bounded", "hybrid-paper": "bounded"}, energy="pin frame", strain="energy"),
    Case("fast_pins_h3e-3", "The same at h = 3e-3 s (3 cm per step), 0.45 s.",
         "stable in the pins' frame; strain within the energy bound.", drape() + ["-hc_pin_velocity", ",".join(map(str, PIN_VELOCITY)), "-hc_dt", 3e-3, "-hc_steps", 150, "-hc_output_every", 1],
         {"implicit": "stable", "hybrid": "stable"}, energy="pin frame", strain="energy"),
    Case("impact_plane", "A flat free 10x10 cloth under 100 m/s^2 gravity hitting a tilted plane 0.5 m below at 10 m/s, 1 s at h = 1/30 s (33 cm per step).",
         "stable; no particle inside the plane's thickness; strain within the energy bound.",
         drape() + FAST + ["-hc_steps", 30, "-hc_output_every", 1], {"implicit": "stable", "hybrid": "stable", "explicit": "blow-up"},
         strain="energy", clearance=plane_clearance((0, 0, -0.5), (0.3, 0, 1), 0.005)),
    Case("impact_sphere", "A flat free 10x10 cloth dropped 25 cm onto a ball of radius 0.25 m (2.2 m/s at contact), a floor below, 1 s at h = 1e-2 s (2.2 cm per step, a fifth of the spacing).",
         "stable; no particle inside the ball or the floor; strain within the energy bound.",
         ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", 1e-2, "-hc_steps", 100, "-hc_output_every", 2] + SPHERE,
         {"implicit": "stable", "hybrid": "stable"}, strain="energy", clearance=sphere_and_floor),
    Case("impact_sphere_h30", "The same drop at h = 1/30 s (7 cm per step at contact, most of the spacing).",
         "stable with the contact inside the solve (the default -hc_contact solve), strain within the energy bound; with -hc_contact project, whose projection out of the ball after the step gains energy here (finding 2), the total-energy check stops it; no particle inside the ball or the floor either way.",
         ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", H, "-hc_steps", 30, "-hc_output_every", 1] + SPHERE,
         {"implicit": "stable", "hybrid": "stable", "implicit-project": "blow-up", "hybrid-project": "blow-up"}, strain="energy", clearance=sphere_and_floor),
    Case("impact_box", "A flat free 10x10 cloth under 100 m/s^2 gravity hitting a table (a box) 0.5 m below at 10 m/s, a floor below, 0.6 s at h = 1e-3 s (1 cm per step).",
         "stable; no particle inside the table or the floor; strain within the energy bound.",
         ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", 1e-3, "-hc_steps", 600, "-hc_output_every", 20] + BOX,
         {"implicit": "stable", "hybrid": "stable"}, strain="energy", clearance=box_and_floor),
    Case("impact_box_h30", "The same impact at h = 1/30 s (33 cm per step, most of the table's height): the cloth beyond the table's edge falls 33 cm in the step its middle stops, across the springs over the edge (finding 5).",
         "stable on the defaults (the contact in the solve, the step iterated where it gains energy), strain within the energy bound; with the paper's single linearisation (-hc_newton_its 1), and with -hc_contact project (finding 2), the total-energy check stops it; no particle inside the table or the floor either way.",
         ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", H, "-hc_steps", 18, "-hc_output_every", 1] + BOX,
         {"implicit": "stable", "hybrid": "stable", "implicit-paper": "blow-up", "hybrid-paper": "blow-up", "implicit-project": "blow-up"},
         strain="energy", clearance=box_and_floor),
    Case("self_fold_h30", "A free 16x16 cloth dropped across a bar 10 cm wide (a box) with self-collision (-hc_effects gravity,box,self), 3 s at h = 1/30 s: its halves swing down under the bar onto each other (without the effect they pass through each other from step 13).",
         "stable; no particle inside the bar; no two faces sharing no corner cross in any frame (the exact check); strain within the energy bound.",
         SELF_FOLD + ["-hc_dt", H, "-hc_steps", 90, "-hc_output_every", 1], {"implicit": "stable", "hybrid": "stable"},
         strain="energy", clearance=box_clearance(*SELF_BAR, 0.005), extra=no_faces_cross),
    Case("self_fold_h1e-3", "The same fold at h = 1e-3 s, 1.5 s.",
         "stable; no particle inside the bar; no two faces sharing no corner cross in any output frame; strain within the energy bound.",
         SELF_FOLD + ["-hc_dt", 1e-3, "-hc_steps", 1500, "-hc_output_every", 10], {"implicit": "stable", "hybrid": "stable"},
         strain="energy", clearance=box_clearance(*SELF_BAR, 0.005), extra=no_faces_cross),
    Case("long_rest", "An 8x8 damped drape (k_s 200, k_c 2000, k_d 0.05) hanging from its corners for 10,000 steps of 1/30 s (333 s).",
         "stable; strain <= 2; from step 5000 to 10000 the energy never rises by more than 1e-10 S, no particle moves more than 1e-9 m, and the kinetic energy ends below 1e-12 S.",
         ["-hc_nx", 8, "-hc_ny", 8, "-hc_ks", 200, "-hc_kc", 2000, "-hc_kd", 0.05, "-hc_dt", H, "-hc_steps", 10000, "-hc_output_every", 1000],
         {"implicit": "stable", "hybrid": "stable"}, extra=comes_to_rest),
]
CASE_BY_NAME = {case.name: case for case in CASES}

FINDINGS = [
    "", "## Findings", "",
    "1. **The hybrid's SOR at large steps, and its CG fallback.** Richardson + SOR (omega 1, at most 2000 sweeps, rtol 1e-6) "
    "cannot converge once h^2 k / m is in the thousands: the 10x10 drape at h = 1/30 s fails its first solve "
    "(DIVERGED_ITS, relative residual about 1e-3) from 10 times the default stiffness on, and so do the damped "
    "drape of `long_rest` and the plane impact. The paper's own range of omega helps: `-pc_sor_omega 1.8` "
    "converges in about 270 sweeps where omega 1 fails; CG (`-ksp_type cg`, symmetric SOR) in about 60 even at "
    "1e6 times the stiffness. So a solve SOR fails is now taken on from its last iterate by CG with symmetric "
    "SOR (`-hc_ksp_fallback cg`, the hybrid's default): at 100 times the stiffness 57 of 60 steps fall back "
    "(2000 sweeps, then about 23 CG iterations) and the run is stable by the case's criterion; `-ksp_type cg` "
    "alone is 24 times faster there. Without the fallback (`-hc_ksp_fallback none`) the failure is loud, and "
    "with `-hc_ksp_fail warn` the inexact solves stay stable (`test_default_sor_falls_back_to_cg_on_stiff_springs`). "
    "The suite's other hybrid runs solve by CG.",
    "2. **Colliders gained energy at large steps (fixed: contact in the solve).** Projecting a particle "
    "that ended a step inside a collider back out along the surface normal after the step (`-hc_contact project`) "
    "leaves the solve unaware of the contact, so the particle's neighbours move as if it had gone through. When "
    "the per-step travel is a large part of the spacing or of the collider, that projection stretches the cloth "
    "and adds elastic energy (measured through Python, stepping a copy without the collider from the same state: "
    "the ball's projection alone added 6.7 J, 2.4 S, over 4 steps): the ball at 1/30 s +1.99 S, the table +0.45 S. "
    "With the contact inside the implicit solve (`-hc_contact solve`, now the default; Baraff-Witkin's filtered "
    "system, docs/effects.md) the ball at 1/30 s stays 0.004 S below its initial energy. The table at 1/30 s "
    "gained 1.57 S with the paper's single linearisation: the cloth beyond its edge falls 33 cm in the step its "
    "middle stops, across the springs over the edge (finding 5); the default now iterates such steps and stays "
    "below its bound (table above), and the total-energy check (finding 3) stops the projection's gains and the "
    "single linearisation's. No particle is ever inside a collider, either way. Pushing a particle out of the box through the "
    "face it came in by rather than the nearest one was tried and measured worse (2 S at 1/30 s).",
    "3. **The blow-up detection and energy that comes in from outside.** Its bound is 10 times the cloth's "
    "energy scale, m_total 9.81 L for a cloth at rest. A cloth dragged by its pins at 10 m/s was stopped as a "
    "blow-up after 0.2 s at h = 1e-3 s: fixed, the scale now counts 2 m_total |u|^2 for pins moving at u "
    "(`src/integrators/blowup.c`). Still flagged: a cloth falling freely for about 2 s (about 10 times its size; the impact "
    "cases have a floor), and a free cloth blown up to the speed of a strong wind. Energy made out of nothing "
    "while the cloth hardly moves escaped it: a 16x16 cloth with k_s 1e8, k_c 1e9 at 1/24 s went from -0.98 J "
    "to 9.8 J in its first step with 0.01 J of kinetic energy (issue 16). A second check now bounds the total "
    "energy (kinetic + elastic + gravity): it may rise at most `-hc_blowup_energy_factor` (1) S above the "
    "initial energy plus the work done on the cloth from outside its energy, by wind, drag and moving pins "
    "(`src/integrators/work.c`, stats `external_work`). It stops that cloth at step 1 with the paper's step "
    "(`tests/test_blowup_energy.py`), the unstable explicit rows here earlier than the kinetic check did, and "
    "the paper's single linearisation and `-hc_contact project` where they gain more than 1 S.",
    "4. **A state set from Python after set-up (fixed).** The output's `initial_kinetic_energy` and "
    "`initial_potential_energy` and the blow-up detection's energy scale were those of the state at set-up, "
    "not of velocities or positions set from Python before the first step. The first step or run now "
    "recomputes them when the positions or velocities changed since (their PetscObjectState; "
    "`test_a_state_set_from_python_is_the_runs_initial_state`). The suite still takes E(0) from the first "
    "output frame for those cases, which now agrees.",
    "5. **The linearised step and large relative motion (fixed on the defaults).** The paper's semi-implicit "
    "step linearises the forces at the start of the step (one Newton iteration of backward Euler). A spring at "
    "its rest length has no stiffness across itself there, so a step that moves its ends a distance d across "
    "it cannot see the stretch sqrt(L^2 + d^2) - L it makes, and the energy rises. Random velocities of 5 m/s "
    "at 1/30 s (neighbours 3 spacings apart per step): +3.4 S in the first step (`random_velocity_h30`); the "
    "flag's first gusts at 1/30 s: up to 9.4 S above the wind's work bound (`wind_gusts_h30`); pins at 11 m/s "
    "at 1e-2 s: +0.01 to 0.02 S in the first step (`fast_pins_h100`); the stiff drape of issue 14 at 1/30 s "
    "gains up to 0.3 S in a step as it swings (docs/energy.md). The default step (issue 16, "
    "`src/integrators/newton.c`) keeps the paper's solution where its end state's total energy is at most the "
    "start's plus the work done on the cloth in the step, and elsewhere iterates it to backward Euler (each "
    "iteration relinearised at the last iterate's end state, with a backtracking line search) until an "
    "iterate gains no energy or the residual is below `-hc_newton_rtol`, at most `-hc_newton_its` (20) "
    "linearisations. Every hard case now meets its bound on the defaults; the `-paper` rows "
    "(`-hc_newton_its 1`) show the paper's step alone, stopped by the total-energy check (finding 3) where it "
    "gains more than 1 S. On the paper's own scenes no step is iterated (docs/energy.md).",
    "6. **The stiff compression's kink (fixed).** A stretched structural spring that the step compresses was "
    "linearised with the stretched side's k, ten times softer than k_c: the step compressed it as if soft and "
    "the energy, counted with k_c, rose (a pin dragged along its row at 10 m/s: +0.0019 S in one step of 1 ms; "
    "`fast_pins_h3e-3`: +0.011 S). Such a spring now gets the compressed Jacobian, -k_c u u^T, when its current "
    "velocity takes it past its rest length within the step (`src/model/springs.c`, `-hc_compression_ahead`): -0.005 S and -0.017 S.",
    "7. **Degenerate geometry is handled.** Springs shorter than 1e-12 of their rest length (`degenerate_1e-13`), "
    "of length exactly 0 (`coincident`) and 1e-7 m long at rest (`folded_mesh`) give no NaN and no division by "
    "zero. An OBJ file with coincident vertices is rejected even at `-hc_mesh_merge_tolerance 0` (as "
    "docs/meshes.md says), so a spring of rest length 0 can come only from the C API (`ClothSetSprings`).",
    "8. **A flaky error parser (fixed).** Under mpiexec rank 0's stdout is a terminal, so the progress line "
    "(`src/cloth/run.c`, no newline of its own) was printed, and a PETSc error that followed it began on the same "
    "line: `tests/conftest.py`'s `petsc_error_message` then missed the whole message and "
    "`test_explicit_blowup_names_the_particle_and_a_safe_step[2]` failed about one run in two. It now finds "
    "the prefix anywhere in a line; the progress line is also off under mpiexec by default now (`-hc_progress`).",
]


@dataclass
class Outcome:
    ok: bool
    verdict: str
    steps: int = 0
    gain: float = float("nan")      # max_t (E(t) - its bound's budget) / S
    strain: float = float("nan")
    clearance: float = None
    ksp_its: int = 0
    failures: list = field(default_factory=list)


def run_case(case, integrator, ranks, workdir):
    """Runs the case; returns its runs.Result (for a state set from Python, the driver's run, with
    the library's error, if any, first in its stdout and as exit status 1)."""
    workdir.mkdir(parents=True, exist_ok=True)
    args = list(case.args) + INTEGRATOR_ARGS[integrator]
    if integrator == "explicit-safe":
        args += ["-hc_dt", case.safe_dt, "-hc_steps", case.safe_steps, "-hc_output_every", 100]
    if case.mesh:
        args = case.mesh(workdir) + args
    name = f"{case.name}_{integrator}_{ranks}"
    if case.python_state is None:
        return stability.run(args, workdir, name, ranks)
    out, spec, result = workdir / f"{name}.h5", workdir / f"{name}.json", workdir / f"{name}.result.json"
    options = {}
    for key, value in zip(args[::2], args[1::2]):
        options[str(key).lstrip("-")] = str(value)
    options["hc_output"] = str(out)
    spec.write_text(json.dumps({"options": options, **case.python_state}))
    proc = runs.run([DRIVER, spec, result], ranks, cwd=workdir, exe=[runs.PYTHON], timeout=TIMEOUT)
    error = json.loads(result.read_text())["error"] if result.exists() else f"driver exited {proc.returncode}: {proc.stderr[-2000:]}"
    return dataclasses.replace(proc, returncode=1 if error else proc.returncode, stdout=(error or "") + proc.stdout, output=out)


def energy_budget(case, m):
    """(E at every step 1..n in the bound's frame, its budget there, the budget of the initial
    state, and a function (t, x, v) -> (kinetic, gravity potential) in that frame)."""
    g, mass = m.data["gravity"], m.data["mesh"]["mass"]
    n = len(m.energy)
    if case.energy == "pin frame":
        u = np.array(PIN_VELOCITY)
        shift = mass.sum() * (g @ u)  # the gravity potential of x - u t is G + M (g.u) t
        frame_energy = lambda t, x, v: (0.5 * np.sum(mass * np.sum((v - u) ** 2, axis=1)), -np.sum(mass * (x @ g)) + shift * t)
        velocity = {k: v for k, _, _, v in m.frames}
        assert len(velocity) == n + 1, "the pins' frame needs every step in the output"
        stats = m.data["stats"]
        kinetic = np.array([0.5 * np.sum(mass * np.sum((velocity[k] - u) ** 2, axis=1)) for k in stats["step"]])
        energy = kinetic + stats["potential_energy"] + shift * stats["time"]
        e0 = 0.5 * np.sum(mass * np.sum((velocity[0] - u) ** 2, axis=1)) + (m.e0 - 0.5 * np.sum(mass * np.sum(velocity[0] ** 2, axis=1)))
        return energy, np.full(n, e0), e0, frame_energy
    budget = np.full(n, m.e0)
    if case.energy == "wind":
        opts = m.data["options"]
        c, w0 = float(stability.option_value(opts, "hc_wind_coefficient")), np.array([float(v) for v in stability.option_value(opts, "hc_wind_velocity").split(",")])
        a, freq = float(stability.option_value(opts, "hc_wind_gust_amplitude")), float(stability.option_value(opts, "hc_wind_gust_frequency"))
        quads = m.data["mesh"]["faces"]
        triangles = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
        frames = {k: x for k, _, x, _ in m.frames}
        assert len(frames) == n + 1, "the wind bound needs every step in the output"
        h = float(m.data["stats"]["time"][0])
        work = []
        for k in range(n):
            x = frames[k]
            area = 0.5 * np.linalg.norm(np.cross(x[triangles[:, 1]] - x[triangles[:, 0]], x[triangles[:, 2]] - x[triangles[:, 0]]), axis=1).sum()
            w = w0 * (1 + a * math.sin(2 * math.pi * freq * k * h))
            work.append(h * c * area * (w @ w) / 4)
        budget = m.e0 + np.cumsum(work)
    frame_energy = lambda t, x, v: (0.5 * np.sum(mass * np.sum(v ** 2, axis=1)), -np.sum(mass * (x @ g)))
    return m.energy, budget, m.e0, frame_energy


def check_stable(case, integrator, m, outcome):
    failures = outcome.failures
    if m.returncode != 0 or not m.complete or m.steps_done != m.steps_requested:
        failures.append(f"the run stopped at step {m.steps_done} of {m.steps_requested} (exit {m.returncode}): "
                        + " ".join(petsc_error_message(m.text))[:600])
    if not m.finite:
        failures.append("not finite")
    if integrator == "hybrid-sor-warn":  # the point: solves that fail, and a run that stays stable
        if not m.ksp_failures:
            failures.append("no solve failed: the case does not test inexact solves")
    elif m.ksp_failures:
        failures.append(f"{m.ksp_failures} failed solves")
    bounded = case.integrators[integrator] == "bounded"
    energy, budget, initial_budget, frame_energy = energy_budget(case, m)
    excess = energy - budget
    outcome.gain = float(np.max(excess) / m.energy_scale) if len(excess) else float("nan")
    if bounded:
        if m.strain > BOUNDED_STRAIN:
            failures.append(f"strain {m.strain:.4g} above {BOUNDED_STRAIN:g}")
        return
    tol = ENERGY_TOL[integrator] * m.energy_scale
    if len(excess) and np.max(excess) > tol:
        k = int(np.argmax(excess))
        failures.append(f"energy {energy[k]:.6g} J at step {k + 1} exceeds its bound {budget[k]:.6g} J by {excess[k] / m.energy_scale:.3g} S (tol {ENERGY_TOL[integrator]:g} S)")
    structural = m.data["springs"][m.data["mesh"]["spring_family"] == 0]
    rest = m.data["rest"][m.data["mesh"]["spring_family"] == 0]
    keep = rest > 0
    ks = float(stability.option_value(m.data["options"], "hc_ks"))
    steps_of = {k: i for i, k in enumerate(m.data["stats"]["step"])}
    for step, t, x, v in m.frames:
        ratio = np.linalg.norm(x[structural[keep, 0]] - x[structural[keep, 1]], axis=1) / rest[keep]
        if case.strain == "energy":
            kinetic, potential = frame_energy(t, x, v)
            available = (budget[steps_of[step]] if step in steps_of else initial_budget) + tol - kinetic - potential
            bound = 1 + math.sqrt(2 * max(available, 0) / ks) / rest[keep].min()
        else:
            bound = case.strain
        if ratio.max() > bound:
            failures.append(f"strain {ratio.max():.4g} above its bound {bound:.4g} at step {step}")
            break
    if case.extra:
        failures += case.extra(m)


def check_loud_failure(case, integrator, m, outcome, solve):
    """The run stopped at a step it names, with a non-zero exit; the file opens, is marked
    incomplete and holds only finite frames from before that step."""
    failures = outcome.failures
    message = " ".join(petsc_error_message(m.text)) or m.text
    if m.returncode == 0:
        failures.append("the run did not stop")
        return
    if solve:
        found = re.search(r"Step (\d+) \(t = [^)]*\): the linear solve failed, DIVERGED_ITS", message)
    else:
        found = re.search(r"Step (\d+) \(t = [^)]*\): (the kinetic energy .* above the bound|the total energy .* rose to .* can explain|the state is no longer finite|the energy is no longer finite).*(kappa = [\d.e+-]+ at particle \d+|kappa is [\d.e+-]+, at particle \d+)", message)
    if not found:
        failures.append(f"no message naming the step{'' if solve else ' and the particle'}: {message[:600]}")
        return
    step = int(found.group(1))
    with hycloth.open(m.data["path"], allow_incomplete=True) as run:
        if run.complete:
            failures.append("the output says complete = 1")
        if run.steps[-1] >= step:
            failures.append(f"the output holds step {run.steps[-1]}, not before the failing step {step}")
        if not all(np.isfinite(run.positions(k)).all() for k in run.steps):
            failures.append("the output holds non-finite positions")
    outcome.verdict = f"{'solve failed' if solve else 'blow-up detected'} at step {step}"


def evaluate(case, integrator, ranks, workdir):
    """Runs a case with one integrator and checks its expectation; never raises on a failed
    check (the Outcome says what failed), so scripts/stability_map can tabulate it."""
    run = run_case(case, integrator, ranks, Path(workdir))
    outcome = Outcome(False, "")
    if not run.output.exists():
        outcome.failures.append(f"no output file (exit {run.returncode}): {' '.join(petsc_error_message(run.text))[:600] or run.text[-600:]}")
        outcome.verdict = "FAILED: " + "; ".join(outcome.failures)
        return outcome
    m = stability.measure(run, initial_from_frame=case.python_state is not None)
    m.data["path"] = run.output
    outcome.steps, outcome.strain, outcome.ksp_its = m.steps_done, m.strain, m.ksp_max_iterations
    if case.clearance is not None:
        outcome.clearance = min(float(np.min(case.clearance(x[~np.isin(np.arange(len(x)), m.data["mesh"]["pinned"])])))
                                for _, _, x, _ in m.frames)
    expected = case.integrators[integrator]
    if expected in ("stable", "bounded"):
        check_stable(case, integrator, m, outcome)
        if outcome.clearance is not None and outcome.clearance < -1e-9:
            outcome.failures.append(f"a particle {-outcome.clearance:.3g} m inside a collider")
        outcome.verdict = expected
    else:
        check_loud_failure(case, integrator, m, outcome, solve=expected == "solve fails")
    outcome.ok = not outcome.failures
    if not outcome.ok:
        outcome.verdict = "FAILED: " + "; ".join(outcome.failures)
    return outcome


RUNS = [(case.name, integrator) for case in CASES for integrator in case.integrators]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("name, integrator", RUNS, ids=[f"{n}-{i}" for n, i in RUNS])
def test_hard_case(tmp_path, name, integrator, ranks):
    """Each case's criterion (CASES: `criterion`, and the module docstring for what stable and
    blow-up mean)."""
    outcome = evaluate(CASE_BY_NAME[name], integrator, ranks, tmp_path)
    assert outcome.ok, f"{name} with {integrator} on {ranks} rank(s): {outcome.verdict}"


def default_sor_case():
    """stiff_1e2 with the hybrid's default solver: Richardson + SOR with its CG fallback, alone
    (failing loudly), and alone with -hc_ksp_fail warn."""
    case = CASE_BY_NAME["stiff_1e2"]
    return Case(case.name, case.what, case.criterion, case.args,
                {"hybrid-default": "stable", "hybrid-sor": "stable", "hybrid-sor-alone": "solve fails", "hybrid-sor-warn": "stable"}, strain=case.strain)


@pytest.mark.parametrize("ranks", [1, 2])
def test_default_sor_falls_back_to_cg_on_stiff_springs(tmp_path, ranks):
    """The hybrid's Richardson + SOR (omega 1, at most 2000 sweeps) at 100 times the default
    stiffness and h = 1/30 s cannot reach rtol 1e-6 (finding 1): the solver policy, the default,
    gives those steps to the stiff KSP, with no fallback. Under -hc_solver ksp (-hc_ksp_fallback cg)
    CG takes each failed solve on: the run is stable by the case's criterion, and its stats count
    the fallbacks. Alone (-hc_ksp_fallback none) the run must stop at its first step naming it
    (DIVERGED_ITS), its file readable and incomplete; with -hc_ksp_fail warn the same inexact
    solves must keep the drape within the stable criterion (energy, strain)."""
    case = default_sor_case()
    for integrator in case.integrators:
        outcome = evaluate(case, integrator, ranks, tmp_path)
        assert outcome.ok, f"{integrator}: {outcome.verdict}"
    with h5py.File(tmp_path / f"{case.name}_hybrid-sor_{ranks}.h5", "r") as f:
        stats = f["stats"][()]
    assert stats["ksp_fallbacks"].sum() > 0 and np.all(stats["ksp_reason"] > 0)
    assert np.all(stats["ksp_residual"] <= 1e-6), stats["ksp_residual"].max()
    # the default, the solver policy, sends these steps to the stiff KSP and never falls back
    with h5py.File(tmp_path / f"{case.name}_hybrid-default_{ranks}.h5", "r") as f:
        stats = f["stats"][()]
    assert stats["ksp_fallbacks"].sum() == 0 and np.all(stats["solver"][stats["implicit_particles"] > 0] > 0)
    assert np.all(stats["ksp_residual"] <= 1e-6), stats["ksp_residual"].max()


@pytest.mark.parametrize("tolerance", [None, "0"])
def test_coincident_vertices_are_rejected(tmp_path, tolerance):
    """The folded mesh without its gap, at the default -hc_mesh_merge_tolerance and at 0: its
    coincident vertices are duplicates (docs/meshes.md: 0 rejects only coincident ones), and the
    file is rejected naming them, before any output is made."""
    args = folded_obj(tmp_path / "folded.obj") + ["-hc_steps", 2] + ([] if tolerance is None else ["-hc_mesh_merge_tolerance", tolerance])
    run = stability.run(args, tmp_path, "rejected")
    message = " ".join(petsc_error_message(run.text))
    assert run.returncode != 0
    shown = "1e-09" if tolerance is None else "0."
    assert re.search(rf"vertex \d+ is 0\.? from vertex \d+ .*within -hc_mesh_merge_tolerance {re.escape(shown)} .*duplicate vertices", message), message
    assert not run.output.exists()


# -- part 3: the stability map's claim, on a few points of its own machinery

@pytest.mark.parametrize("ks", [25, 1600, 102400])
def test_explicit_is_stable_where_kappa_is_at_most_0_2(tmp_path, ks):
    """Every map point with kappa <= 0.2 is stable with explicit integration (hycloth.stability
    defines the scene and "stable"): here at kappa = 0.05 and 0.2 for three stiffnesses."""
    for kappa in (0.05, 0.2):
        point = stability.map_point("explicit", ks, stability.dt_at_kappa(ks, kappa), tmp_path)
        assert point.kappa <= 0.2 + 1e-12 and point.stable, point


@pytest.mark.parametrize("ks", [25, 102400])
def test_hybrid_is_stable_at_every_step(tmp_path, ks):
    """Every map point is stable with the hybrid, from kappa = 0.2 to 4 times the explicit
    limit and to the map's largest step."""
    for dt in (stability.dt_at_kappa(ks, 0.2), 4 * stability.linear_limit_dt(ks), stability.MAP_DT[-1]):
        point = stability.map_point("hybrid", ks, dt, tmp_path, stability.HYBRID_CG)
        assert point.stable, point


@pytest.mark.parametrize("ranks", [1, 2])
def test_a_state_set_from_python_is_the_runs_initial_state(tmp_path, ranks):
    """Velocities set from Python after set-up (random_velocity, tests/stability_driver.py) are the
    run's initial state: the output's initial energies are the first frame's (finding 4)."""
    case = CASE_BY_NAME["random_velocity"]
    run = run_case(case, "implicit", ranks, tmp_path)
    assert run.returncode == 0, run.text[-2000:]
    with h5py.File(run.output, "r") as f:
        mass, v0 = f["mesh"]["mass"][()], f["steps"]["000000"]["velocity"][()]
        kinetic = 0.5 * np.sum(mass * np.sum(v0 ** 2, axis=1))
        assert kinetic > 1.0  # the random velocities, not the cloth at rest
        assert f.attrs["initial_kinetic_energy"] == pytest.approx(kinetic, rel=1e-12)
