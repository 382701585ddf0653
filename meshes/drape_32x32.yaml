# The paper's larger drape: a 32x32 cloth (5826 springs) hanging from its two top corners, settling.
hc_integrator: hybrid
hc_nx: 32
hc_ny: 32
hc_pins: top_left,top_right
hc_ks: 25
hc_kc: 250
hc_kshear: 10
hc_kbend: 0.5
hc_kd: 0.005
hc_dt: 1e-3
hc_steps: 3000
hc_output_every: 30
hc_effects: gravity,drag
hc_drag_coefficient: 0.5
hc_output: drape_32x32.h5
