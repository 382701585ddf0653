# The default scene, spelled out: a 32x32 cloth of 1 m x 1 m hanging from its two top corners.
# Run: build/hycloth -options_file_yaml meshes/hanging.yaml   (any value can be overridden: -hc_nx 64)
hc_integrator: hybrid
hc_dt: 1e-3
hc_steps: 2000
hc_nx: 32
hc_ny: 32
hc_width: 1.0
hc_height: 1.0
hc_density: 0.2
hc_orientation: vertical
hc_ks: 25
hc_kc: 250
hc_kshear: 10
hc_kbend: 0.5
hc_kd: 0.005
hc_pins: top_left,top_right
hc_effects: gravity
hc_gravity: 0,0,-9.81
hc_output: hanging.h5
hc_output_every: 20
