"""Checkpoint and restart (-hc_checkpoint, -hc_restart): a resumed run ends bit for bit where the
uninterrupted run ends on the same number of ranks, and to solver tolerance on another; its output
file ends up as the uninterrupted run's; a checkpoint that fails to be written leaves the previous
one as it was; bad restarts are refused by name and touch no file."""
import hashlib
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import hycloth
from hycloth import runs

from conftest import h5_str, kill_run, petsc_error_message, run_hycloth

# A scene where every part of the state matters: gusting wind (a function of time), pins moving
# through the air, a floor to land on
SCENE = ["-hc_nx", 8, "-hc_ny", 8, "-hc_dt", 2e-3, "-hc_output_every", 10,
         "-hc_effects", "gravity,wind,plane", "-hc_wind_velocity", "3,1,0",
         "-hc_wind_gust_amplitude", 0.5, "-hc_wind_gust_frequency", 2,
         "-hc_plane_point", "0,0,-1.2", "-hc_pin_velocity", "0,0,-1"]
INTEGRATORS = ["explicit", "rk4", "implicit", "hybrid", "bdf2", "hybrid_bdf2"]  # bdf2's checkpoint keeps its previous state
STEP_OF = {"explicit": 2e-4, "rk4": 2e-4}  # explicit ones at a step they are stable at


def scene(integrator):
    args = SCENE + ["-hc_integrator", integrator]
    if integrator in STEP_OF:
        args += ["-hc_dt", STEP_OF[integrator]]
    return args


def frames(path):
    """Every output step's position and velocity, and the stats without their wall times."""
    with h5py.File(path, "r") as f:
        steps = {name: (f["steps"][name]["position"][()], f["steps"][name]["velocity"][()])
                 for name in f["steps"]}
        stats = f["stats"][()]
        return steps, {name: stats[name] for name in stats.dtype.names if name != "wall_seconds"}, dict(f.attrs)


def assert_same_run(resumed, uninterrupted, exact=True):
    steps_a, stats_a, attrs_a = frames(resumed)
    steps_b, stats_b, _ = frames(uninterrupted)
    assert sorted(steps_a) == sorted(steps_b)
    assert attrs_a["complete"] == 1
    for name in steps_b:
        for a, b in zip(steps_a[name], steps_b[name]):
            if exact:
                np.testing.assert_array_equal(a, b, err_msg=f"step {name}")
            else:
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-9, err_msg=f"step {name}")
    for field in stats_b:
        assert len(stats_a[field]) == len(stats_b[field])
        if exact or field in ("step", "time"):
            np.testing.assert_array_equal(stats_a[field], stats_b[field], err_msg=field)


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_resumed_run_is_bit_identical(tmp_path, integrator, ranks):
    """Stop at step 40 with a checkpoint, let the output run on to step 60 without one (as a run
    killed between checkpoints would), resume from the checkpoint: the output file must end up
    equal, bit for bit, to the uninterrupted 100-step run's, and the steps after the checkpoint
    must have been replaced, not kept."""
    args = scene(integrator)
    run_hycloth(args + ["-hc_steps", 100, "-hc_output", "full.h5"], ranks, tmp_path)
    run_hycloth(args + ["-hc_steps", 40, "-hc_output", "part.h5", "-hc_checkpoint", "ck.h5",
                        "-hc_checkpoint_every", 20], ranks, tmp_path)
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        assert f.attrs["step"] == 40
    run_hycloth(args + ["-hc_steps", 60, "-hc_output", "part.h5"], ranks, tmp_path)
    run_hycloth(args + ["-hc_steps", 100, "-hc_output", "part.h5", "-hc_checkpoint", "ck.h5",
                        "-hc_restart", "ck.h5"], ranks, tmp_path)
    assert_same_run(tmp_path / "part.h5", tmp_path / "full.h5")
    with h5py.File(tmp_path / "part.h5", "r") as f:
        assert f.attrs["restarts"] == 1 and f.attrs["steps"] == 100
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        assert f.attrs["step"] == 100  # the last step always gets one
    xmf = (tmp_path / "part.xmf").read_text()
    assert xmf.count("<Grid Name=\"step") == 11 and xmf == (tmp_path / "full.xmf").read_text().replace("full.h5", "part.h5")


def test_resume_on_other_ranks_and_into_a_new_file(tmp_path):
    """A checkpoint written on 1 rank resumes on 2 into a file of its own, which starts at the
    checkpoint's step; the state agrees with the uninterrupted run to the solver's tolerance."""
    args = scene("hybrid") + ["-ksp_rtol", 1e-12]
    run_hycloth(args + ["-hc_steps", 100, "-hc_output", "full.h5"], 1, tmp_path)
    run_hycloth(args + ["-hc_steps", 50, "-hc_output", "none", "-hc_checkpoint", "ck.h5"], 1, tmp_path)
    run_hycloth(args + ["-hc_steps", 100, "-hc_output", "rest.h5", "-hc_restart", "ck.h5"], 2, tmp_path)
    with h5py.File(tmp_path / "rest.h5", "r") as f, h5py.File(tmp_path / "full.h5", "r") as g:
        assert f.attrs["complete"] == 1 and f.attrs["first_step"] == 50
        assert sorted(f["steps"]) == [f"{s:06d}" for s in range(50, 101, 10)]
        np.testing.assert_array_equal(f["stats"]["step"], np.arange(51, 101))
        for name in f["steps"]:
            np.testing.assert_allclose(f["steps"][name]["position"][()], g["steps"][name]["position"][()],
                                       rtol=0, atol=1e-9)


def test_resume_after_sigkill(tmp_path):
    """A 2-rank run killed by SIGKILL after some checkpoints resumes from its last checkpoint and
    ends bit for bit where the uninterrupted run ends."""
    args = ["-hc_nx", 16, "-hc_ny", 16, "-hc_steps", 3000, "-hc_output_every", 50,
            "-hc_checkpoint", "ck.h5", "-hc_checkpoint_every", 100]
    proc = subprocess.Popen(runs.command(args + ["-hc_output", "killed.h5"], 2), cwd=tmp_path,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (tmp_path / "ck.h5").exists():
            assert proc.poll() is None, f"the run exited ({proc.returncode}) before its first checkpoint"
            assert time.monotonic() < deadline, "no checkpoint after 120 s"
            time.sleep(0.01)
        time.sleep(0.3)
        assert proc.poll() is None, "the run ended before it could be killed"
    finally:
        kill_run(proc)
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        killed_at = f.attrs["step"]
    assert 0 < killed_at < 3000
    with h5py.File(tmp_path / "killed.h5", "r") as f:
        assert f.attrs["complete"] == 0
    # the uninterrupted run, writing its own checkpoint elsewhere
    run_hycloth(args[:-4] + ["-hc_output", "full.h5"], 2, tmp_path)
    run_hycloth(args + ["-hc_output", "killed.h5", "-hc_restart", "ck.h5"], 2, tmp_path)
    assert_same_run(tmp_path / "killed.h5", tmp_path / "full.h5")


def test_failed_checkpoint_keeps_the_last_good_one(tmp_path):
    """A checkpoint is written to FILE.tmp and renamed over FILE only once complete. When the write
    fails (here FILE.tmp is a directory, so it cannot be created), the run stops with an error that
    names the checkpoint, and FILE is byte for byte the previous good checkpoint, which resumes."""
    args = scene("hybrid") + ["-hc_output", "none", "-hc_checkpoint", "ck.h5"]
    run_hycloth(args + ["-hc_steps", 20], 1, tmp_path)
    good = digest(tmp_path / "ck.h5")
    (tmp_path / "ck.h5.tmp").mkdir()
    proc = run_hycloth(args + ["-hc_steps", 40], 1, tmp_path, check=False)
    assert proc.returncode != 0
    message = " ".join(petsc_error_message(proc.stdout + proc.stderr))
    assert "-hc_checkpoint ck.h5" in message and "ck.h5.tmp" in message, proc.stdout + proc.stderr
    assert digest(tmp_path / "ck.h5") == good
    # a leftover FILE.tmp of a crash mid-write does not matter either: it is overwritten
    shutil.rmtree(tmp_path / "ck.h5.tmp")
    (tmp_path / "ck.h5.tmp").write_bytes(b"half a checkpoint")
    run_hycloth(args + ["-hc_steps", 40, "-hc_restart", "ck.h5"], 1, tmp_path)
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        assert f.attrs["step"] == 40
    assert not (tmp_path / "ck.h5.tmp").exists()


BAD_RESTARTS = {
    "no such file": (["-hc_restart", "missing.h5"], ["-hc_restart missing.h5", "cannot open"]),
    "an output file, not a checkpoint": (["-hc_restart", "out.h5"], ["-hc_restart out.h5", "not a hycloth checkpoint"]),
    "another cloth": (["-hc_restart", "ck.h5", "-hc_nx", 9], ["-hc_restart ck.h5", "another cloth", "particles 64"]),
    "another step": (["-hc_restart", "ck.h5", "-hc_dt", 1e-3], ["-hc_restart ck.h5", "-hc_dt 0.002"]),
    "nothing left to run": (["-hc_restart", "ck.h5", "-hc_steps", 20], ["-hc_restart ck.h5", "step 20", "-hc_steps 20"]),
    "another run's output": (["-hc_restart", "ck.h5", "-hc_output", "other.h5"], ["-hc_output other.h5", "does not hold step 20"]),
    "checkpoint between output steps": (["-hc_checkpoint", "ck2.h5", "-hc_checkpoint_every", 15], ["-hc_checkpoint_every 15", "-hc_output_every 10"]),
    "checkpoint onto the output": (["-hc_checkpoint", "out.h5"], ["-hc_checkpoint out.h5", "-hc_output"]),
    # the model, the integrator and the output cadence are the checkpoint's: each named with both values
    "another integrator, stiffer": (["-hc_restart", "ck.h5", "-hc_integrator", "implicit", "-hc_ks", 250],
                                    ["-hc_restart ck.h5", "-hc_integrator hybrid there, implicit here", "-hc_ks 25 there, 250 here"]),
    "another density": (["-hc_restart", "ck.h5", "-hc_density", 0.3], ["-hc_density 0.2 there, 0.3 here"]),
    "other pins": (["-hc_restart", "ck.h5", "-hc_pins", "top"], ["-hc_pins top_left,top_right there, top here"]),
    "other effects": (["-hc_restart", "ck.h5", "-hc_effects", "gravity,wind"], ["-hc_effects gravity,wind,plane there, gravity,wind here"]),
    "another wind": (["-hc_restart", "ck.h5", "-hc_wind_velocity", "3,1,1"], ["-hc_wind_velocity 3,1,0 there, 3,1,1 here"]),
    "another output cadence": (["-hc_restart", "ck.h5", "-hc_output_every", 5, "-hc_checkpoint_every", 5],
                               ["-hc_output_every 10 there, 5 here"]),
    "another newton": (["-hc_restart", "ck.h5", "-hc_newton_its", 3], ["-hc_newton_its 20 there, 3 here"]),
}


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("case", list(BAD_RESTARTS))
def test_bad_restart_is_refused_and_touches_nothing(tmp_path, case, ranks):
    args = scene("hybrid")
    run_hycloth(args + ["-hc_steps", 20, "-hc_output", "out.h5", "-hc_checkpoint", "ck.h5"], 1, tmp_path)
    run_hycloth(args + ["-hc_steps", 10, "-hc_output", "other.h5"], 1, tmp_path)
    before = {p.name: digest(p) for p in tmp_path.iterdir()}
    extra, expected = BAD_RESTARTS[case]
    proc = run_hycloth(args + ["-hc_steps", 40, "-hc_output", "out.h5"] + extra, ranks, tmp_path, check=False)
    assert proc.returncode != 0
    message = " ".join(petsc_error_message(proc.stdout + proc.stderr))
    for part in expected:
        assert part in message, proc.stdout + proc.stderr
    assert {p.name: digest(p) for p in tmp_path.iterdir()} == before


def test_what_a_restart_may_change_is_recorded(tmp_path):
    """-hc_steps, how it solves and the rank count may change on restart; the output file says
    what changed at which step (root attribute "resumed"), and "settings" holds the options the
    file's run read."""
    args = scene("hybrid")
    run_hycloth(args + ["-hc_steps", 20, "-hc_output", "out.h5", "-hc_checkpoint", "ck.h5"], 1, tmp_path)
    run_hycloth(args + ["-hc_steps", 30, "-hc_output", "out.h5", "-hc_checkpoint", "ck.h5", "-hc_restart", "ck.h5"], 1, tmp_path)
    run_hycloth(args + ["-hc_steps", 40, "-hc_output", "out.h5", "-hc_checkpoint", "ck.h5", "-hc_restart", "ck.h5",
                        "-hc_ksp_fallback", "none", "-ksp_rtol", 1e-10], 2, tmp_path)
    with h5py.File(tmp_path / "out.h5", "r") as f:
        assert f.attrs["complete"] == 1 and f.attrs["restarts"] == 2
        assert h5_str(f.attrs["resumed"]).splitlines() == [
            "step 20: -hc_steps 30 (was 20)",
            "step 30: -hc_ksp_fallback none (was cg), -hc_steps 40 (was 30), ranks 2 (was 1)"]
        settings = dict(line.split(" ", 1) for line in h5_str(f.attrs["settings"]).splitlines())
        assert settings["hc_integrator"] == "hybrid" and settings["hc_effects"] == "gravity,wind,plane"
        assert settings["hc_wind_velocity"] == "3,1,0" and settings["hc_dt"] == "0.002"
    info = subprocess.run([sys.executable, "-m", "hycloth", "info", tmp_path / "out.h5"], capture_output=True, text=True, check=True).stdout
    assert "resumed at step 30: -hc_ksp_fallback none (was cg), -hc_steps 40 (was 30), ranks 2 (was 1)" in info
    with hycloth.open(tmp_path / "out.h5") as results:
        assert results.settings["hc_integrator"] == "hybrid" and len(results.resumed) == 2
