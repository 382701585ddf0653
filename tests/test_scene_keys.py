"""Scene files are checked: an unknown hc_ key is an error with a hint, and so is a known one the
scene does not use; PETSc's own keys are left to the unused-option warning."""
import re

import pytest

from conftest import REPO, run_hycloth, petsc_error_message


def scene(tmp_path, text):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("ranks", [1, 2])
def test_unknown_key_is_an_error_with_a_hint(tmp_path, ranks):
    path = scene(tmp_path, "hc_steps: 3\nhc_dtt: 0.01\n")
    proc = run_hycloth(["-options_file_yaml", path, "-hc_output", tmp_path / "x.h5"], ranks=ranks, cwd=tmp_path, check=False)
    assert proc.returncode != 0
    message = "\n".join(petsc_error_message(proc.stdout + proc.stderr))
    assert f"{path}, line 2: unknown key 'hc_dtt'; did you mean 'hc_dt'?" in message
    assert not (tmp_path / "x.h5").exists()


def test_unknown_key_without_a_near_match(tmp_path):
    path = scene(tmp_path, "hc_steps: 3\nhc_colour_of_the_sky: blue\n")
    proc = run_hycloth(["-options_file_yaml", path, "-hc_output", tmp_path / "x.h5"], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert any("unknown key 'hc_colour_of_the_sky'" in line and "did you mean" not in line for line in petsc_error_message(proc.stdout + proc.stderr))


def test_known_key_the_scene_does_not_use(tmp_path):
    path = scene(tmp_path, "hc_steps: 3\nhc_effects: gravity\nhc_wind_velocity: 1,0,0\n")
    proc = run_hycloth(["-options_file_yaml", path, "-hc_output", tmp_path / "x.h5"], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert any("line 3: key 'hc_wind_velocity' is not used by this scene" in line for line in petsc_error_message(proc.stdout + proc.stderr))
    assert not (tmp_path / "x.h5").exists()


def test_good_scene_with_regions_and_petsc_keys(tmp_path):
    path = scene(tmp_path, "hc_steps: 3\nhc_regions: 1\nhc_region1_rect: 0,3,0,3\nhc_region1_ks: 50\nksp_type: cg\nksp_typo: 1\n")
    proc = run_hycloth(["-options_file_yaml", path, "-hc_output", tmp_path / "x.h5"], cwd=tmp_path)
    # a misspelt PETSc key is not an error, but it is not silent either
    assert "option -ksp_typo 1 was set but never used" in proc.stdout


def test_the_known_options_are_every_option_of_help(tmp_path):
    # the hint's candidate list in src/scene.c must hold every -hc_ option that -help prints
    proc = run_hycloth(["-help", "-hc_steps", "1", "-hc_output", "none", "-hc_effects", "gravity,drag,wind,plane,sphere,box",
                        "-hc_mesh", REPO / "meshes" / "square_quad.obj"], cwd=tmp_path)
    printed = set(re.findall(r"^\s+-(hc_[a-z0-9_]+)", proc.stdout, re.M))
    assert {"hc_dt", "hc_wind_implicit", "hc_box_min", "hc_mesh"} <= printed
    source = (REPO / "src" / "scene.c").read_text()
    missing = sorted(o for o in printed if f'"{o}"' not in source and not re.match(r"hc_region\d+_", o))
    assert not missing, f"-help prints options that src/scene.c does not know: {missing}"
