# The paper's flag made stiff: meshes/flag.yaml with k_s = k_c = 1e3 N/m (the stiff drape's), otherwise
# the same 16x12 flag pinned along its left edge in the same gusting wind; every free particle fails
# the criterion at its 1 ms step. The accuracy study runs it at an animation's frame, 1/30 s.
# Run: build/hycloth -options_file_yaml meshes/stiff_flag.yaml
hc_integrator: hybrid
hc_nx: 16
hc_ny: 12
hc_width: 0.9
hc_height: 0.6
hc_pins: left
hc_ks: 1e3
hc_kc: 1e3
hc_kshear: 30
hc_kbend: 1
hc_kd: 0.01
hc_dt: 1e-3
hc_steps: 3000
hc_output_every: 30
hc_effects: gravity,wind
hc_wind_velocity: 6,1.5,0
hc_wind_coefficient: 1.5
hc_wind_gust_amplitude: 0.4
hc_wind_gust_frequency: 1.5
hc_wind_implicit: true
hc_output: stiff_flag.h5
