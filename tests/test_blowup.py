"""A step that blows up stops the run loudly: the step, the particle and the likely cause are
named, the exit is non-zero, and the output keeps what it had at its last output step, marked
incomplete."""
import re

import h5py
import numpy as np
import pytest

from conftest import run_hycloth, petsc_error_message, stopped_run_message


@pytest.mark.parametrize("ranks", [1, 2])
def test_explicit_blowup_names_the_particle_and_a_safe_step(tmp_path, ranks):
    out = tmp_path / "run.h5"
    # the default scene's compressed springs (kc 250) are far past kappa = 0.2 at 1 ms for explicit
    message = stopped_run_message(["-hc_integrator", "explicit", "-hc_steps", "2000", "-hc_output", out], ranks, tmp_path)
    m = re.search(r"Step (\d+) \(t = [^)]*\): (?:the kinetic energy .* above the bound|the total energy .* rose to .* can explain)"
                  r".* kappa = ([\d.e+]+) at particle (\d+) "
                  r"with explicit integration .* lower -hc_dt below ([\d.e-]+), where kappa = 0.2, or use -hc_integrator hybrid", message)
    assert m, message
    step, kappa, particle, dt = int(m.group(1)), float(m.group(2)), int(m.group(3)), float(m.group(4))
    assert kappa > 0.2 and 0 <= particle < 1024 and dt < 1e-3
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 0
        stats = f["stats"][:]
        last = sorted(f["steps"])[-1]
        # everything up to the last output step before the bad one, flushed then (none but the
        # initial frame when the total-energy check stops the run within the first output interval)
        assert int(last) < step and int(last) > step - 20
        assert (stats["step"][-1] == int(last)) if len(stats) else int(last) == 0
        assert np.isfinite(f["steps"][last]["position"][:]).all() and np.isfinite(stats["kinetic_energy"]).all()


def test_the_suggested_step_is_stable(tmp_path):
    # the same run at the step the message suggests, for long enough to have blown up before
    proc = run_hycloth(["-hc_integrator", "explicit", "-hc_steps", "300", "-hc_output", "none"], cwd=tmp_path, check=False)
    dt = float(re.search(r"lower -hc_dt below ([\d.e-]+)", proc.stdout + proc.stderr).group(1))
    steps = int(0.3 / dt)
    run_hycloth(["-hc_integrator", "explicit", "-hc_dt", str(dt), "-hc_steps", str(steps), "-hc_output", "none"], cwd=tmp_path)


def test_non_finite_state_is_caught_at_once(tmp_path):
    proc = run_hycloth(["-hc_integrator", "explicit", "-hc_ks", "1e6", "-hc_steps", "100", "-hc_output", "none"], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    message = " ".join(petsc_error_message(proc.stdout + proc.stderr))
    step = int(re.search(r"Step (\d+)", message).group(1))
    assert step < 10 and "kappa = " in message


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("dt", ["1e-2", "3e-2"])
def test_stiff_hybrid_at_a_large_step_stays_stable(tmp_path, ranks, dt):
    # h^2 k/m near 4e4 at the corners: the explicit update is a far worse initial guess than zero
    # there (its residual 25,000 |b|), which used to fail the solve and blow the cloth up
    out = tmp_path / "stiff.h5"
    steps = str(int(0.5 / float(dt)))
    run_hycloth(["-hc_nx", "8", "-hc_ny", "8", "-hc_width", "0.5", "-hc_height", "0.5", "-hc_ks", "1e5", "-hc_kc", "1e5",
                 "-hc_kshear", "2.5e4", "-hc_kbend", "2e3", "-hc_kd", "0.001", "-hc_dt", dt, "-hc_steps", steps,
                 "-hc_output_every", steps, "-hc_output", out], ranks=ranks, cwd=tmp_path)
    with h5py.File(out, "r") as f:
        s = f["stats"][:]
        assert f.attrs["complete"] == 1 and np.all(s["ksp_reason"] > 0)
        # a damped cloth hanging from its corners at this step: it stays near rest
        assert s["kinetic_energy"].max() < 1e-3
