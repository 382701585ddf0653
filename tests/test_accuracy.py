"""The accuracy study's machinery (hycloth.accuracy, scripts/accuracy_study) on a tiny
case, a 5x5 pendulum for 0.1 s: the error of a run against itself is zero, the error falls as
the step falls, a blow-up is counted as unstable, and the study's CSV has a row per
configuration. Nothing here looks at wall time."""
import csv
import math
import subprocess
import sys
from argparse import Namespace

import pytest
from hycloth import accuracy
from hycloth.accuracy import Config, Scene, energy_error, position_error, run, slope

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


def test_the_csv_has_a_row_per_configuration(tmp_path):
    subprocess.run([sys.executable, str(REPO / "scripts" / "accuracy_study"), "--tiny", "--out", str(tmp_path)],
                   check=True, capture_output=True, text=True, timeout=240)
    with open(tmp_path / "accuracy.csv") as f:
        rows = list(csv.DictReader(f))
    plan = accuracy.tiny_plan(Namespace(repeats=0, large=False))
    per_scene = 2 + len(plan.explicit_dts) + len(plan.rk4_dts) + len(accuracy.sweep_configs(plan))
    expected = {"reference": 2 * len(plan.scenes), "sweep": (per_scene - 2) * len(plan.scenes),
                "fig2": len(accuracy.FIG2_METHODS) * len(plan.fig2_sizes),
                "order": sum(len(d) for d in plan.order_dts.values())}
    counts = {study: sum(r["study"] == study for r in rows) for study in expected}
    assert counts == expected
    sweep = [r for r in rows if r["study"] == "sweep"]
    assert len({r["label"] for r in sweep}) == len(sweep)  # one row per configuration, none twice
    assert all(r["stable"] == "1" and float(r["position_error"]) > 0 for r in sweep)
    reference_row = next(r for r in rows if r["study"] == "reference" and r["method"] == "reference")
    assert float(reference_row["position_error"]) == 0
    page = (tmp_path / "accuracy.md").read_text()
    assert "## Verdicts" in page and "scripts/accuracy --tiny" in page
    for name in ("pareto", "omega", "fig2", "orders"):
        assert (tmp_path / "images" / f"accuracy_{name}.png").stat().st_size > 0
