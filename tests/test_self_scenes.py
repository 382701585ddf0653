"""The self-collision scenes (issue 18), meshes/fold.yaml and meshes/twist.yaml: run without their
self effect, at 1 and 2 ranks, the exact check (hycloth.intersections) finds crossing faces in
some frame of each, so a test that they have none with the effect can fail; the twist's pins
follow their circles (radius and place along the axis kept to round-off, angle = rate t); a
twisted run resumed from a checkpoint ends bit for bit as the uninterrupted one; the pins' work is
counted in the energy balance; bad twists are refused by name."""
import h5py
import numpy as np
import pytest

import hycloth
from hycloth.intersections import frames_with_crossings

from conftest import REPO, run_hycloth

SCENES = {name: REPO / "meshes" / f"{name}.yaml" for name in ("fold", "twist")}
# the scenes name self-collision; these runs leave it out
WITHOUT_SELF = {"fold": "gravity,box", "twist": "gravity,drag"}


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_scene_crosses_itself_without_self_collision(tmp_path, name, ranks):
    out = tmp_path / f"{name}.h5"
    run_hycloth(["-options_file_yaml", SCENES[name], "-hc_effects", WITHOUT_SELF[name], "-hc_output", out], ranks, tmp_path)
    with hycloth.open(out) as run:
        assert run.complete and run.steps[-1] == run.requested_steps
        found = frames_with_crossings(run)
    assert 0 not in found  # the flat start has none: the check is not fooled by neighbours
    assert found, f"{name}: no frame with crossing faces, so a self-collision test on it could not fail"
    first = min(found)
    print(f"{name} at {ranks} ranks: first crossing frame step {first} ({found[first]} face pairs); "
          f"{len(found)} of the frames cross, at most {max(found.values())} pairs")


def twist_axis(x0):
    """The axis as pin_motion.c finds it: the pins split at the centre of their bounding box's
    longest side, the line through the two ends' centroids."""
    lo, hi = x0.min(axis=0), x0.max(axis=0)
    d = int(np.argmax(hi - lo))
    end = x0[:, d] >= 0.5 * (lo[d] + hi[d])
    g0, g1 = x0[~end].mean(axis=0), x0[end].mean(axis=0)
    return 0.5 * (g0 + g1), (g1 - g0) / np.linalg.norm(g1 - g0)


# every integrator's step, and -hc_adapt_tol's substeps (the pins' points at the substeps' ends)
CIRCLE_RUNS = {
    "hybrid": ([], 2000, 1e-3),
    "hybrid-adapt": (["-hc_adapt_tol", 1e-4], 400, 1e-3),
    "implicit": (["-hc_integrator", "implicit"], 400, 1e-3),
    "explicit": (["-hc_integrator", "explicit", "-hc_dt", 2e-4], 2000, 2e-4),
    "rk4": (["-hc_integrator", "rk4", "-hc_dt", 2e-4], 2000, 2e-4),
    "bdf2": (["-hc_integrator", "bdf2"], 400, 1e-3),
    "moving": (["-hc_pin_velocity", "0.1,0,-0.2"], 400, 1e-3),  # the axis moves with the pins
}


@pytest.mark.parametrize("ranks,how", [(1, "hybrid"), (2, "hybrid")] + [(1, how) for how in CIRCLE_RUNS if how != "hybrid"])
def test_twisted_pins_follow_their_circles(tmp_path, ranks, how):
    rate = 3.0
    extra, steps, dt = CIRCLE_RUNS[how]
    u = np.array([float(c) for c in extra[1].split(",")]) if how == "moving" else np.zeros(3)
    run_hycloth(["-options_file_yaml", SCENES["twist"], "-hc_effects", WITHOUT_SELF["twist"], "-hc_pin_twist_rate", rate, "-hc_steps", steps,
                 "-hc_output_every", steps // 20] + extra + ["-hc_output", "t.h5"], ranks, tmp_path)
    with hycloth.open(tmp_path / "t.h5") as run:
        pins = run.mesh.pinned
        x0 = run.positions(0)[pins]
        point, axis = twist_axis(x0)
        along0 = (x0 - point) @ axis
        r0 = x0 - point - np.outer(along0, axis)
        radius0 = np.linalg.norm(r0, axis=1)
        assert radius0.min() > 0.01
        for step in run.steps[1:]:
            t = run.time(step)
            x = run.positions(step)[pins] - u * t
            along = (x - point) @ axis
            r = x - point - np.outer(along, axis)
            np.testing.assert_allclose(along, along0, rtol=0, atol=1e-12)
            np.testing.assert_allclose(np.linalg.norm(r, axis=1), radius0, rtol=0, atol=1e-12)
            angle = np.arctan2(np.cross(r0, r) @ axis, np.einsum("ij,ij->i", r0, r))
            expected = np.sign(along0) * rate * t
            off = np.angle(np.exp(1j * (angle - expected)))  # the difference, wrapped
            assert np.abs(off).max() < 1e-10, (step, np.abs(off).max())
            # the velocity is the chord of the step (of the last substep with -hc_adapt_tol): 2 r sin(rate h / 2) / h long
            if "-hc_adapt_tol" not in extra:
                speed = np.linalg.norm(run.velocities(step)[pins] - u, axis=1)
                np.testing.assert_allclose(speed, 2 * radius0 * np.sin(rate * dt / 2) / dt, rtol=1e-9)


@pytest.mark.parametrize("ranks", [1, 2])
def test_twisted_run_resumes_bit_for_bit(tmp_path, ranks):
    args = ["-options_file_yaml", SCENES["twist"], "-hc_output_every", 20]  # with self-collision, which keeps nothing between steps
    run_hycloth(args + ["-hc_steps", 100, "-hc_output", "full.h5"], ranks, tmp_path)
    run_hycloth(args + ["-hc_steps", 40, "-hc_output", "part.h5", "-hc_checkpoint", "ck.h5"], ranks, tmp_path)
    run_hycloth(args + ["-hc_steps", 100, "-hc_output", "part.h5", "-hc_restart", "ck.h5"], ranks, tmp_path)
    with h5py.File(tmp_path / "full.h5", "r") as a, h5py.File(tmp_path / "part.h5", "r") as b:
        assert sorted(a["steps"]) == sorted(b["steps"])
        for name in a["steps"]:
            for field in ("position", "velocity"):
                np.testing.assert_array_equal(a["steps"][name][field][()], b["steps"][name][field][()], err_msg=f"{name} {field}")


def test_pins_work_is_counted(tmp_path):
    """The twisting pins do work on the cloth; the run's energy stays within it (damping only
    takes energy away), and without the work it would not."""
    run_hycloth(["-options_file_yaml", SCENES["twist"], "-hc_effects", WITHOUT_SELF["twist"], "-hc_steps", 1000, "-hc_output_every", 100,
                 "-hc_output", "w.h5"], 1, tmp_path)
    with hycloth.open(tmp_path / "w.h5") as run:
        stats = run.stats
        e0 = sum(run.initial_energies)
    energy = stats["kinetic_energy"] + stats["potential_energy"]
    work = stats["external_work"]
    assert work[-1] > 0
    assert np.all(energy <= e0 + work + 1e-6 * np.abs(e0))
    assert energy.max() > e0 + 1e-3  # the pins put energy in: a check without their work would fail


@pytest.mark.parametrize("args,message", [
    (["-hc_pins", "top_left"], "-hc_pin_motion twist needs pins at two ends"),
    (["-hc_pin_motion", "spin"], "-hc_pin_motion must be one of linear, twist"),
    (["-hc_pin_twist_rate", "nan"], "-hc_pin_twist_rate must be a finite number"),
    (["-hc_pin_motion", "linear"], "-hc_pin_twist_rate 3.14159 turns the pins of -hc_pin_motion twist only"),
])
def test_bad_twists_are_refused_by_name(tmp_path, args, message):
    result = run_hycloth(["-options_file_yaml", SCENES["twist"], "-hc_steps", 2] + args, 1, tmp_path, check=False)
    assert result.returncode != 0 and message in result.stderr + result.stdout
