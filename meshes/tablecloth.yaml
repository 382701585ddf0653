# The paper's motivating scene: a square cloth falling onto a square table (a box collider), its
# corners hanging over the edges; the far corner hardly feels the near one.
hc_integrator: hybrid
hc_nx: 40
hc_ny: 40
hc_width: 1.6
hc_height: 1.6
hc_orientation: horizontal
hc_origin: -0.3,-0.3,0.05
hc_pins: none
hc_ks: 50
hc_kc: 500
hc_kshear: 20
hc_kbend: 0.5
hc_kd: 0.005
hc_dt: 1e-3
hc_steps: 2500
hc_output_every: 25
hc_effects: gravity,box,drag
hc_drag_coefficient: 0.3
hc_box_min: 0,0,-0.75
hc_box_max: 1,1,0
hc_box_friction: 0.4
hc_box_thickness: 0.005
hc_output: tablecloth.h5
