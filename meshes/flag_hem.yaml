# Ours, heterogeneous: the flag with a heavy, stiff hem along its free (right) edge, two columns
# of particles four times as heavy with springs far stiffer (1000 N/m against 60; 5000 in
# compression against 100). The hem fails the criterion
# and goes implicit; the light body (soft in compression) stays explicit but for its border.
hc_integrator: hybrid
hc_nx: 16
hc_ny: 12
hc_width: 0.9
hc_height: 0.6
hc_pins: left
hc_ks: 60
hc_kc: 100
hc_kshear: 20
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
hc_output: flag_hem.h5
hc_regions: 1
hc_region1_rect: 14,15,0,11
hc_region1_mass_scale: 4
hc_region1_ks: 1000
hc_region1_kc: 5000
hc_region1_kshear: 300
