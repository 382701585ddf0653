"""The accuracy study's machinery (hycloth.accuracy, scripts/accuracy_study) on tiny
cases, a 5x5 pendulum for 0.1 s and a 5x5 stiff drape for three frames of 1/30 s: the error of a
run against itself is zero, the error falls as the step falls, a blow-up is counted as unstable,
the study's CSV has a row per configuration (adaptive, bdf2 and 2-rank ones among them) and the
columns of the adaptive runs. Nothing here looks at wall time."""
import csv
import math
import subprocess
import sys
from argparse import Namespace

import pytest
from hycloth import accuracy
from hycloth.accuracy import ANIMATION_FRAME, Config, Scene, energy_error, position_error, run, slope

from conftest import REPO

TINY = Scene("tiny", "meshes/pendulum.yaml", 0.1, ["-hc_nx", 5, "-hc_ny", 5])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return run(TINY, Config("reference", "rk4", 1e-4), tmp_path_factory.mktemp("reference"))


def test_reference_against_itself_is_zero(reference, tmp_path):
    assert reference.ok and len(reference.times) == 6  # the initial frame and five at 0.02 s
    assert position_error(reference, reference) == 0
    assert energy_error(reference, reference) == 0
    # a second run of the same configuration is the same to the last bit (1 rank)
    again = run(TINY, Config("reference", "rk4", 1e-4), tmp_path)
    assert position_error(again, reference) == 0


@pytest.mark.parametrize("integrator", ["explicit", "implicit"])
def test_error_decreases_as_the_step_decreases(reference, tmp_path, integrator):
    dts = [1e-3, 5e-4, 2.5e-4] if integrator == "explicit" else [5e-3, 2.5e-3, 1e-3]
    solver = ["-ksp_rtol", "1e-12"] if integrator == "implicit" else []
    errors = [position_error(run(TINY, Config(integrator, integrator, dt, solver), tmp_path), reference) for dt in dts]
    assert all(math.isfinite(x) and x > 0 for x in errors), errors
    assert errors[0] > errors[1] > errors[2], errors
    assert 0.7 < slope(dts, errors) < 1.3, errors  # first order


def test_a_blowup_is_unstable_not_a_crash(reference, tmp_path):
    blown = run(TINY, Config("explicit", "explicit", 2e-2), tmp_path, repeats=3)
    assert not blown.ok and blown.steps_done < blown.steps
    assert "kinetic energy" in blown.message
    assert len(blown.walls) == 1  # a failed configuration is not repeated
    assert math.isnan(position_error(blown, reference))


def test_a_scene_frame_interval_sets_the_frames(tmp_path):
    # a stiff scene writes a frame every 1/30 s, and its frames land there whatever the step
    stiff = Scene("stiff", "meshes/stiff_drape.yaml", 2 * ANIMATION_FRAME, ["-hc_nx", 5, "-hc_ny", 5], ANIMATION_FRAME)
    fine = run(stiff, Config("rk4", "rk4", ANIMATION_FRAME / 100), tmp_path)
    coarse = run(stiff, Config("hybrid", "hybrid", ANIMATION_FRAME / 4), tmp_path)
    assert fine.ok and coarse.ok and len(fine.times) == len(coarse.times) == 3
    assert math.isfinite(position_error(coarse, fine)) and fine.per_frame() == pytest.approx(fine.wall / 2)
    with pytest.raises(ValueError):
        run(stiff, Config("rk4", "rk4", 1e-3), tmp_path)  # 1 ms does not divide 1/30 s


def test_an_adaptive_run_counts_its_substeps(reference, tmp_path):
    adaptive = run(TINY, Config("bdf2 adaptive", "bdf2", accuracy.FRAME, ["-hc_adapt_tol", 1e-4], {"tol": 1e-4}), tmp_path)
    fixed = run(TINY, Config("bdf2", "bdf2", 5e-3), tmp_path)
    assert adaptive.ok and fixed.ok
    steps = round(TINY.duration / accuracy.FRAME)
    assert adaptive.steps == steps and adaptive.substeps > steps  # the controller took smaller substeps
    assert adaptive.rejected_substeps >= 0 and 0 < adaptive.dt_min <= adaptive.dt_max <= accuracy.FRAME * (1 + 1e-9)
    assert fixed.substeps == fixed.steps and fixed.rejected_substeps == 0 and fixed.dt_min == fixed.dt_max == 5e-3
    assert math.isfinite(position_error(adaptive, reference))


def tiny_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    subprocess.run([sys.executable, str(REPO / "scripts" / "accuracy_study"), "--tiny", "--out", str(out)],
                   check=True, capture_output=True, text=True, timeout=240)
    with open(out / "accuracy.csv") as f:
        return out, list(csv.DictReader(f))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return tiny_study(tmp_path_factory)


def test_the_csv_has_a_row_per_configuration(study):
    out, rows = study
    plan = accuracy.tiny_plan(Namespace(repeats=0, large=False))
    sweep_rows, more_rows = 0, 0
    for scene_set in plan.sets:
        for sc in scene_set.scenes:
            for ranks in scene_set.ranks:
                n = (len(scene_set.explicit_dts) + len(scene_set.rk4_dts) + len(accuracy.default_configs(scene_set, ranks))
                     + len(accuracy.adaptive_configs(plan, sc, ranks)))
                if ranks == 1:
                    sweep_rows += n + len(accuracy.sweep_configs(scene_set))
                else:
                    more_rows += n
    expected = {"reference": 2 * len(plan.scenes), "sweep": sweep_rows, "ranks": more_rows,
                "fig2": len(accuracy.FIG2_METHODS) * len(plan.fig2_sizes),
                "order": sum(len(d) for d in plan.order_dts.values())}
    counts = {name: sum(r["study"] == name for r in rows) for name in expected}
    assert counts == expected
    assert more_rows > 0 and {r["scene"] for r in rows if r["study"] == "sweep"} == {s.name for s in plan.scenes}
    for name in ("sweep", "ranks"):
        mine = [r for r in rows if r["study"] == name]
        assert len({(r["scene"], r["label"]) for r in mine}) == len(mine)  # one row per configuration, none twice
        assert all(r["stable"] == "1" and float(r["position_error"]) > 0 for r in mine)
    assert {r["ranks"] for r in rows if r["study"] == "ranks"} == {"2"}
    assert {r["integrator"] for r in rows if r["study"] == "sweep"} >= {"explicit", "rk4", "bdf2"}
    reference_row = next(r for r in rows if r["study"] == "reference" and r["method"] == "reference")
    assert float(reference_row["position_error"]) == 0
    page = (out / "accuracy.md").read_text()
    assert "## Verdicts" in page and "scripts/accuracy --tiny" in page
    assert "## Error-controlled substeps" in page and "## 1 and 2 ranks" in page
    for name in ("pareto", "omega", "fig2", "orders"):
        assert (out / "images" / f"accuracy_{name}.png").stat().st_size > 0


def test_the_csv_has_the_adaptive_columns(study):
    _, rows = study
    for column in ("tol", "ranks", "substeps", "rejected_substeps", "dt_min", "dt_max", "frame_interval"):
        assert column in rows[0], column
    adaptive = [r for r in rows if r["method"].endswith(" adaptive")]
    assert adaptive and all(r["tol"] != "" and float(r["tol"]) > 0 for r in adaptive)
    assert all(int(r["substeps"]) >= int(r["steps"]) and int(r["rejected_substeps"]) >= 0 for r in adaptive)
    assert all(r["tol"] == "" for r in rows if not r["method"].endswith(" adaptive"))
    # each scene's frames every frame interval: the stiff scene's 1/30 s, the others' 0.02 s
    intervals = {r["scene"]: float(r["frame_interval"]) for r in rows if r["study"] == "sweep"}
    assert intervals == {"pendulum": accuracy.FRAME, "stiff_drape": pytest.approx(ANIMATION_FRAME)}
