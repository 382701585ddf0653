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


# one option of each part that reads options: the hint's candidates are the keys the cloth's option
# helpers recorded (src/options.c), not a list typed by hand
@pytest.mark.parametrize("option", ["hc_newton_rtol", "hc_contact_depth", "hc_ksp_fallback", "hc_hybrid_threshold", "hc_blowup_factor",
                                    "hc_subregion_solve", "hc_compression_ahead", "hc_mesh_merge_tolerance", "hc_pin_velocity", "hc_checkpoint_every"])
def test_a_misspelt_option_of_any_part_gets_its_hint(tmp_path, option):
    typo = option[:-2] + option[-1] + option[-2]  # the last two letters swapped
    path = scene(tmp_path, f"hc_steps: 3\n{typo}: 1\n")
    proc = run_hycloth(["-options_file_yaml", path, "-hc_output", tmp_path / "x.h5"], cwd=tmp_path, check=False)
    assert proc.returncode != 0
    assert f"unknown key '{typo}'; did you mean '{option}'?" in "\n".join(petsc_error_message(proc.stdout + proc.stderr))

