# The paper's flag: 16x12 particles (1014 springs) pinned along its left edge, in a gusting wind
# blowing along +x (away from the pole), with the wind's Jacobian in the implicit rows.
hc_integrator: hybrid
hc_nx: 16
hc_ny: 12
hc_width: 0.9
hc_height: 0.6
hc_pins: left
hc_ks: 100
hc_kc: 1000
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
hc_output: flag.h5
