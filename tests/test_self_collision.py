"""Self-collision (-hc_effects ...,self; issue 18): the fold and twist scenes, which cross
themselves without the effect (tests/test_self_scenes.py), have no crossing faces in any output
frame with it, at 1, 2 and 3 ranks, by the exact check of hycloth.intersections (brute force
over every pair of triangles sharing no corner, so it misses nothing a broad phase could); every
step of the fold's first contacts is free of crossings too; the effect acts (its /stats columns
count pairs repelled); its log events show only when it is named; bad options are refused by name.
"""
import numpy as np
import pytest

import hycloth
from hycloth.intersections import frames_with_crossings

from conftest import REPO, run_hycloth

SCENES = {name: REPO / "meshes" / f"{name}.yaml" for name in ("fold", "twist")}


def run_with_self(tmp_path, name, ranks, extra=()):
    """The scene as its one command runs it: its file names the self effect"""
    assert any(line.startswith("hc_effects:") and "self" in line for line in SCENES[name].read_text().splitlines())
    out = tmp_path / f"{name}_{ranks}.h5"
    run_hycloth(["-options_file_yaml", SCENES[name], *extra, "-hc_output", out], ranks, tmp_path)
    return out


@pytest.mark.parametrize("ranks", [1, 2, 3])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_no_frame_crosses_with_self_collision(tmp_path, name, ranks):
    out = run_with_self(tmp_path, name, ranks)
    with hycloth.open(out) as run:
        assert run.complete and run.steps[-1] == run.requested_steps
        found = frames_with_crossings(run)
        stats = run.stats
    assert not found, f"{name} at {ranks} ranks: crossing faces at steps {found}"
    assert stats["self_contacts"].sum() > 0  # the layers met: the check above is about something
    print(f"{name} at {ranks} ranks: repelled pairs {stats['self_contacts'].sum()}, impacts {stats['self_impacts'].sum()} "
          f"in {(stats['self_impacts'] > 0).sum()} steps, kept by the fail-safe {stats['self_frozen'].sum()}")


@pytest.mark.parametrize("ranks", [1, 2])
def test_every_step_of_the_first_contacts_is_free_of_crossings(tmp_path, ranks):
    """Without the effect the fold first crosses at step 350: every step up to 500 is written and checked."""
    out = run_with_self(tmp_path, "fold", ranks, ["-hc_steps", 500, "-hc_output_every", 1])
    with hycloth.open(out) as run:
        assert len(run.steps) == 501
        found = frames_with_crossings(run)
        stats = run.stats
    assert not found, f"crossing faces at steps {found}"
    assert stats["self_contacts"][300:].sum() > 0


def test_ranks_agree_through_the_first_contacts(tmp_path):
    """Solved to round-off (CG to 1e-13), 1, 2 and 3 ranks agree to 1e-6 m through the fold's first contacts (steps
    315 to 340): the pairs are checked once, by their owners, and the corrections averaged, not applied in the
    ranks' order. (Later, with thousands of pairs in contact, a pair just inside the thickness on one rank count
    and just outside on another changes the trajectory: they drift apart, as contact makes any two runs.)"""
    tight = ["-hc_steps", 340, "-hc_output_every", 340, "-ksp_type", "cg", "-pc_type", "jacobi", "-ksp_rtol", 1e-13, "-ksp_atol", 1e-30]
    ends, contacts = {}, {}
    for ranks in (1, 2, 3):
        out = run_with_self(tmp_path, "fold", ranks, tight)
        with hycloth.open(out) as run:
            ends[ranks] = run.positions(340)
            contacts[ranks] = run.stats["self_contacts"]
    assert contacts[1][314:].sum() > 0  # the layers have met
    for ranks in (2, 3):
        np.testing.assert_array_equal(contacts[ranks], contacts[1])
        off = np.abs(ends[ranks] - ends[1]).max()
        print(f"fold at 340 steps: {ranks} ranks against 1: {off:.3g} m")
        assert off < 1e-6


def test_effect_not_named_costs_nothing(tmp_path):
    """Without `self` no self-collision event is logged; with it, each phase's is (330 steps: the layers meet at 315)."""
    without = run_hycloth(["-options_file_yaml", SCENES["fold"], "-hc_effects", "gravity,box", "-hc_steps", 330, "-hc_output", "none", "-log_view"], 1,
                          tmp_path).stdout
    named = run_hycloth(["-options_file_yaml", SCENES["fold"], "-hc_steps", 330, "-hc_output", "none", "-log_view"], 1, tmp_path).stdout
    for event in ("ClothSelfHalo", "ClothSelfBroad", "ClothSelfNarrow", "ClothSelfResponse", "ClothEffect_self"):
        assert event not in without
        assert event in named


@pytest.mark.parametrize("args,message", [
    (["-hc_self_thickness", "-1"], "-hc_self_thickness"),
    (["-hc_self_friction", "nan"], "-hc_self_friction"),
    (["-hc_self_rounds", "-2"], "-hc_self_rounds"),
    (["-hc_self_stiffness", "-1"], "-hc_self_stiffness"),
])
def test_bad_self_options_are_refused_by_name(tmp_path, args, message):
    result = run_hycloth(["-options_file_yaml", SCENES["fold"], "-hc_steps", 2, "-hc_output", "none", *args], 1, tmp_path, check=False)
    assert result.returncode != 0 and message in result.stderr + result.stdout


@pytest.mark.parametrize("ranks", [1, 2])
def test_resumes_bit_for_bit_in_contact(tmp_path, ranks):
    """The effect keeps nothing from one step to the next that a checkpoint would need: a fold resumed at step 350,
    with its layers in contact, ends bit for bit as the uninterrupted run."""
    args = ["-options_file_yaml", SCENES["fold"], "-hc_output_every", 25]
    run_hycloth(args + ["-hc_steps", 400, "-hc_output", "full.h5"], ranks, tmp_path)
    run_hycloth(args + ["-hc_steps", 350, "-hc_output", "part.h5", "-hc_checkpoint", "ck.h5", "-hc_checkpoint_every", 350], ranks, tmp_path)
    run_hycloth(args + ["-hc_steps", 400, "-hc_output", "part.h5", "-hc_restart", "ck.h5"], ranks, tmp_path)
    with hycloth.open(tmp_path / "full.h5") as full, hycloth.open(tmp_path / "part.h5") as part:
        assert full.stats["self_contacts"][349:].sum() > 0  # in contact after the restart
        np.testing.assert_array_equal(part.positions(400), full.positions(400))
        np.testing.assert_array_equal(part.velocities(400), full.velocities(400))


def test_repulsion_in_the_step_makes_its_particles_implicit(tmp_path):
    """-hc_self_implicit (the default): the pairs closer than the thickness at a step's start repel inside the step,
    their particles implicit whatever the criterion says. At h = 2e-4 s the criterion keeps the fold almost all
    explicit (under 3 implicit particles a step before contact); in contact far more are implicit with it than
    without, the step itself keeps most pairs apart (far fewer left for the corrections after it), and either way no
    faces cross."""
    args = ["-hc_dt", 2e-4, "-hc_steps", 2000, "-hc_output_every", 100]
    stats = {}
    for implicit in ("true", "false"):
        out = run_with_self(tmp_path, "fold", 1, args + ["-hc_self_implicit", implicit])
        with hycloth.open(out) as run:
            assert not frames_with_crossings(run)
            stats[implicit] = run.stats
    before, contact = slice(0, 1500), slice(1600, 2000)
    for s in stats.values():
        assert s["implicit_particles"][before].mean() < 5 and s["self_contacts"][contact].sum() > 0
    assert stats["true"]["implicit_particles"][contact].mean() > 10 * stats["false"]["implicit_particles"][contact].mean()
    assert stats["true"]["self_contacts"].sum() < 0.5 * stats["false"]["self_contacts"].sum()
