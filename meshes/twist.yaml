# A cloth pinned at both short ends and twisted: the left end's pins turn one way about the axis
# joining the ends, the right end's the other way (-hc_pin_motion twist), 1.5 turns each over 3 s,
# so the middle wraps onto itself, kept from passing through itself by self-collision (-hc_effects
# ...,self; issue 18). Without it (-hc_effects gravity,drag) its layers cross (tests/test_self_scenes.py).
hc_integrator: hybrid
hc_nx: 24
hc_ny: 12
hc_width: 1.0
hc_height: 0.5
hc_orientation: horizontal
hc_origin: 0,0,0
hc_pins: left,right
hc_pin_motion: twist
hc_pin_twist_rate: 3.14159265358979
hc_ks: 50
hc_kc: 500
hc_kshear: 5
hc_kbend: 0.05
hc_kd: 0.005
hc_dt: 1e-3
hc_steps: 3000
hc_output_every: 25
hc_effects: gravity,drag,self
hc_drag_coefficient: 0.3
hc_output: twist.h5
