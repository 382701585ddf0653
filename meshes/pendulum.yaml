# The paper's speed scene: a 10x10 cloth pinned at one corner, released from horizontal, swinging.
hc_integrator: hybrid
hc_nx: 10
hc_ny: 10
hc_orientation: horizontal
hc_pins: top_left
hc_ks: 400
hc_kc: 4000
hc_kshear: 100
hc_kbend: 5
hc_kd: 0.01
hc_dt: 1e-3
hc_steps: 2000
hc_output_every: 20
hc_effects: gravity
hc_output: pendulum.h5
