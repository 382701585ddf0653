# A cloth dropped across a thin bar (a long, thin box collider under its middle column of
# particles): its two halves swing down on either side, past each other under the bar and back,
# folding onto each other, kept from passing through each other by self-collision (-hc_effects
# ...,self; issue 18). Without it (-hc_effects gravity,box) its layers cross (tests/test_self_scenes.py).
hc_integrator: hybrid
hc_nx: 25
hc_ny: 25
hc_width: 1.0
hc_height: 1.0
hc_orientation: horizontal
hc_origin: 0,0,0.05
hc_pins: none
hc_ks: 50
hc_kc: 500
hc_kshear: 5
hc_kbend: 0.05
hc_kd: 0.001
hc_dt: 1e-3
hc_steps: 1500
hc_output_every: 25
hc_effects: gravity,box,self
hc_box_min: 0.49,-0.25,-0.02
hc_box_max: 0.51,1.25,0
hc_box_friction: 0.9
hc_box_thickness: 0.005
hc_output: fold.h5
