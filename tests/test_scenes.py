"""Every shipped scene runs, briefly, at 1 and 2 ranks, with finite results and its colliders
recorded in the output."""
import h5py
import numpy as np
import pytest

import hycloth

from conftest import REPO, run_hycloth

SCENES = sorted((REPO / "meshes").glob("*.yaml"))


def test_the_paper_scenes_are_shipped():
    names = {s.stem for s in SCENES}
    assert {"pendulum", "drape_25x9", "drape_32x32", "flag", "tablecloth"} <= names


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("scene", SCENES, ids=[s.stem for s in SCENES])
def test_scene_smoke_run(tmp_path, scene, ranks):
    out = tmp_path / "run.h5"
    # options after the file override it
    run_hycloth(["-options_file_yaml", scene, "-hc_steps", "40", "-hc_output_every", "20", "-hc_output", out], ranks=ranks, cwd=tmp_path)
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 1 and len(f["stats"]) == 40
        for k in f["steps"]:
            assert np.all(np.isfinite(f["steps"][k]["position"][:])) and np.all(np.isfinite(f["steps"][k]["velocity"][:]))
        colliders = set(f["colliders"])
    with hycloth.open(out) as run:
        effects = set(run.options.get("hc_effects", "gravity").split(","))
    # exactly the colliders the scene names are recorded, for pictures
    assert colliders == effects & {"plane", "sphere", "box"}
