# The paper's drape: a 25x9 cloth (1182 springs; the paper says 1202) hanging from its two top
# corners, settling under gravity with spring damping and a little air drag.
hc_integrator: hybrid
hc_nx: 25
hc_ny: 9
hc_width: 1.5
hc_height: 0.54
hc_pins: top_left,top_right
hc_ks: 100
hc_kc: 1000
hc_kshear: 30
hc_kbend: 1
hc_kd: 0.01
hc_dt: 1e-3
hc_steps: 3000
hc_output_every: 30
hc_effects: gravity,drag
hc_drag_coefficient: 0.5
hc_output: drape_25x9.h5
