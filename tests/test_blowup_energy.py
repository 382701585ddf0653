"""The total-energy blow-up check (issue 16, src/integrators/blowup.c) and the default step that
never gains energy (src/integrators/newton.c): a stiff cloth whose springs the paper's linearised
step over-stretches makes energy out of nothing while it hardly moves, which the kinetic-energy
check cannot see; the total energy (kinetic + elastic + gravity) may rise only by the work done
on the cloth from outside (wind, drag, moving pins: work.c) and -hc_blowup_energy_factor times
the energy scale."""
import re

import h5py
import numpy as np
import pytest

from conftest import run_hycloth, stopped_run_message

# a 16x16 cloth pinned at a corner, k_s 1e8 and k_c 1e9, at h = 1/24 s (the case)
STIFF = ["-hc_nx", 16, "-hc_ny", 16, "-hc_ks", 1e8, "-hc_kc", 1e9, "-hc_dt", 1 / 24, "-hc_pins", "top_left", "-hc_steps", 48, "-hc_output_every", 1]


def energies(path):
    with h5py.File(path) as f:
        s = f["stats"][:]
        e0 = f.attrs["initial_kinetic_energy"] + f.attrs["initial_potential_energy"]
        return e0, s["kinetic_energy"] + s["potential_energy"], s


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["hybrid", "implicit"])
def test_the_paper_step_gaining_energy_is_stopped(tmp_path, integrator, ranks):
    """With the paper's single linearisation the first step takes the total energy from -0.98 J to
    about 10 J while the kinetic energy stays near 0.01 J: the run stops at step 1 with what was
    measured, the output marked incomplete"""
    out = tmp_path / "run.h5"
    message = stopped_run_message(STIFF + ["-hc_integrator", integrator, "-hc_newton_its", 1, "-hc_output", out], ranks, tmp_path)
    m = re.search(r"Step (\d+) \(t = [^)]*\): the total energy \(kinetic \+ elastic \+ gravity\) rose to ([\d.e+-]+) J from ([\d.e+-]+) J at the start, "
                  r"more than the ([\d.e+-]+) J done on the cloth from outside .* energy scale ([\d.e+-]+) J \(-hc_blowup_energy_factor\) can explain; "
                  r"the kinetic energy is ([\d.e+-]+) J", message)
    assert m, message
    step, energy, start, work, scale, kinetic = int(m.group(1)), *map(float, m.groups()[1:])
    assert step == 1 and start < 0 and energy > start + scale and work == 0
    assert kinetic < 0.1 * scale  # what the kinetic-energy check (10 S) could not have seen
    assert "with %s integration the linearised step is the likely cause" % integrator in message
    with h5py.File(out) as f:
        assert f.attrs["complete"] == 0


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["hybrid", "implicit"])
def test_the_default_step_never_gains_energy(tmp_path, integrator, ranks):
    """On the defaults the same cloth runs its 2 s: where the paper's step would gain energy the
    step is iterated (Newton on backward Euler) until it gains none, so the total energy never
    rises, step after step"""
    out = tmp_path / "run.h5"
    run_hycloth(STIFF + ["-hc_integrator", integrator, "-hc_output", out], ranks=ranks, cwd=tmp_path)
    e0, e, stats = energies(out)
    scale = abs(e0)  # the rises allowed below are round-off of it
    assert len(e) == 48 and np.all(np.diff(np.concatenate([[e0], e])) <= 1e-9 * scale)
    assert stats["newton_iterations"].max() > 1  # the paper's step was not kept everywhere


def test_work_done_by_moving_pins_is_no_blowup(tmp_path):
    """A cloth dragged by its pins at (10, 0, 5) m/s gains about 27 J in 1 s, far above 0.1 of its
    energy scale: counted as the pins' work it stops nothing, where without it the check would fire"""
    out = tmp_path / "pins.h5"
    u = np.array([10.0, 0, 5])
    run_hycloth(["-hc_nx", 12, "-hc_ny", 12, "-hc_pin_velocity", "10,0,5", "-hc_dt", 1 / 30, "-hc_steps", 30, "-hc_output_every", 1,
                 "-hc_blowup_energy_factor", 0.1, "-hc_output", out], cwd=tmp_path)
    e0, e, _ = energies(out)
    with h5py.File(out) as f:
        mass, x0 = f["mesh/mass"][()], f["mesh/rest_position"][()]
        assert f.attrs["complete"] == 1
    # the energy scale as blowup.c counts it: m g L + |E(0)| (at rest) + 2 m |u|^2
    scale = mass.sum() * 9.81 * np.linalg.norm(x0.max(axis=0) - x0.min(axis=0)) + abs(e0) + 2 * mass.sum() * u @ u
    assert e.max() - e0 > 0.5 * scale


def test_work_done_by_wind_is_no_blowup(tmp_path):
    """A free cloth blown by a steady 10 m/s wind (and no gravity) gains kinetic energy from the
    wind alone; counted as the wind's work, a bound of 0.01 of the energy scale stops nothing"""
    out = tmp_path / "wind.h5"
    run_hycloth(["-hc_nx", 8, "-hc_ny", 8, "-hc_pins", "none", "-hc_effects", "wind", "-hc_wind_velocity", "0,10,0", "-hc_dt", 1e-2, "-hc_steps", 50,
                 "-hc_output_every", 1, "-hc_blowup_energy_factor", 0.01, "-hc_output", out], cwd=tmp_path)
    e0, e, _ = energies(out)
    with h5py.File(out) as f:
        assert f.attrs["complete"] == 1
    assert e[-1] - e0 > 0.05  # joules the wind gave
