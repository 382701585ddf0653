# The stiff drape (issue 14's benchmark scene): cloth as people simulate it, stiff, at an animation
# step. N x N particles (override -hc_nx/-hc_ny), 1 m square, lying flat at z = 1, held by the two
# corners of row 0, falling under gravity; h = 1/30 s, 2 s. Every particle is implicit here
# (kappa in the hundreds to thousands).
# Run: build/hycloth -options_file_yaml meshes/stiff_drape.yaml -hc_nx 64 -hc_ny 64
hc_integrator: hybrid
hc_dt: 0.0333333333333333333
hc_steps: 60
hc_nx: 32
hc_ny: 32
hc_width: 1.0
hc_height: 1.0
hc_density: 0.2
hc_orientation: horizontal
hc_origin: 0,0,1
hc_ks: 1e3
hc_kc: 1e3
hc_kshear: 500
hc_kbend: 0.01
hc_kd: 0
hc_pins: top_left,top_right
hc_effects: gravity
hc_output: stiff_drape.h5
hc_output_every: 3
