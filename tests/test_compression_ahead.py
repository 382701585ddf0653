"""-hc_compression_ahead (default true): a stretched structural spring that the step's velocity
compresses gets the compressed Jacobian, -kc u u^T (model/springs.c). Off, the step is the paper's
as METHOD.md writes it. The option changes a trajectory only where the rule fires: a pin dragged
along its row compresses the springs ahead of it, and there the rule keeps the step from gaining
the energy the soft stretched tangent lets in; where it cannot fire (kc = ks, or no implicit
spring) the two runs are the same to the last bit."""
import h5py
import numpy as np
import pytest

from conftest import run_hycloth

DRAGGED = ["-hc_nx", "10", "-hc_ny", "10", "-hc_pins", "top_left", "-hc_pin_velocity", "10,0,0", "-hc_effects", "none",
           "-hc_dt", "1e-3", "-hc_steps", "10", "-hc_output_every", "1", "-ksp_rtol", "1e-12"]


def run(tmp_path, name, args, ranks=1):
    out = tmp_path / f"{name}.h5"
    run_hycloth(args + ["-hc_output", out], ranks=ranks, cwd=tmp_path)
    with h5py.File(out) as f:
        last = sorted(f["steps"])[-1]
        stats = f["stats"][:]
        return np.array(f["steps"][last]["position"]), stats["kinetic_energy"] + stats["potential_energy"]


@pytest.mark.parametrize("ranks", [1, 2])
def test_the_rule_changes_a_dragged_cloth_and_keeps_its_energy_down(tmp_path, ranks):
    x_on, e_on = run(tmp_path, "on", DRAGGED + ["-hc_integrator", "implicit"], ranks)
    x_off, e_off = run(tmp_path, "off", DRAGGED + ["-hc_integrator", "implicit", "-hc_compression_ahead", "false"], ranks)
    assert np.abs(x_on - x_off).max() > 1e-6, "the rule did not fire on springs a pin compresses"
    # the paper's step, linearised with the stretched side's k, compresses them as if soft and gains energy
    assert e_off[0] > e_on[0]


@pytest.mark.parametrize("integrator,args", [
    ("implicit", ["-hc_kc", "25"]),  # kc = ks: the compressed Jacobian is the stretched one's axial part
    ("hybrid", ["-hc_kc", "25"]),
    ("explicit", ["-hc_dt", "1e-4"]),  # no implicit spring
])
def test_the_option_changes_nothing_where_the_rule_cannot_fire(tmp_path, integrator, args):
    base = DRAGGED + ["-hc_integrator", integrator] + args
    x_on, e_on = run(tmp_path, "on", base)
    x_off, e_off = run(tmp_path, "off", base + ["-hc_compression_ahead", "false"])
    assert np.array_equal(x_on, x_off)
    assert np.array_equal(e_on, e_off)
