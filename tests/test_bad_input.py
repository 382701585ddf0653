"""Bad input stops hycloth with a PETSc error naming the option and the value, before it creates
any output; a misspelled option only warns; a YAML scene file sets options that the command line
can override."""
import re

import h5py
import pytest

from conftest import SMALL, h5_str, petsc_error_message, run_hycloth

# (id, arguments, option the message must name, value it must name or None)
BAD_VALUES = [
    ("dt_zero", ["-hc_dt", "0"], "-hc_dt", "0"),
    ("dt_negative", ["-hc_dt", "-1"], "-hc_dt", "-1"),
    ("dt_nan", ["-hc_dt", "nan"], "-hc_dt", "nan"),
    ("steps_zero", ["-hc_steps", "0"], "-hc_steps", "0"),
    ("nx_one", ["-hc_nx", "1"], "-hc_nx", "1"),
    ("ny_zero", ["-hc_ny", "0"], "-hc_ny", "0"),
    ("width_zero", ["-hc_width", "0"], "-hc_width", "0"),
    ("height_negative", ["-hc_height", "-2"], "-hc_height", "-2"),
    ("density_zero", ["-hc_density", "0"], "-hc_density", "0"),
    ("mass_negative", ["-hc_mass", "-1"], "-hc_mass", "-1"),
    ("ks_zero", ["-hc_ks", "0"], "-hc_ks", "0"),
    ("kc_nan", ["-hc_kc", "nan"], "-hc_kc", "nan"),
    ("kshear_negative", ["-hc_kshear", "-1"], "-hc_kshear", "-1"),
    ("kd_negative", ["-hc_kd", "-1"], "-hc_kd", "-1"),
    ("pin_index_past_end", ["-hc_pin_indices", "64"], "-hc_pin_indices", "64"),  # 8x8: 0..63
    ("pin_index_negative", ["-hc_pin_indices", "-1"], "-hc_pin_indices", "-1"),
    ("pin_name_unknown", ["-hc_pins", "middle"], "-hc_pins", "middle"),
    ("integrator_unknown", ["-hc_integrator", "leapfrog"], "-hc_integrator", "leapfrog"),
    ("effect_unknown", ["-hc_effects", "magnetism"], "-hc_effects", "magnetism"),
]
# Errors found on every rank or only where the mesh lives (rank 0) must still end a 2-rank run
TWO_RANK_IDS = {"dt_negative", "nx_one", "pin_index_past_end", "integrator_unknown", "effect_unknown"}


def rank_params(cases, two_rank_ids):
    params = [pytest.param(case, 1, id=f"{case[0]}-1rank") for case in cases]
    params += [pytest.param(case, 2, id=f"{case[0]}-2ranks") for case in cases if case[0] in two_rank_ids]
    return params


def assert_failed_cleanly(proc):
    """A non-zero exit of the program's own choosing: not a crash, not a success."""
    output = proc.stdout + proc.stderr
    assert proc.returncode > 0, f"exit status {proc.returncode}, expected an error exit\n{output}"
    assert "Caught signal" not in output and "exited on signal" not in output, output
    return output


def assert_names(message_lines, *words):
    """Some line of the error message names every word (as a whole token, e.g. 0 but not 0.5)."""
    def has(line, word):
        return re.search(r"(?<![\w.])" + re.escape(word) + r"(?![\w])", line) is not None

    assert any(all(has(line, w) for w in words) for line in message_lines), (
        f"no error message line names {words}; message was:\n" + "\n".join(message_lines))


def scene_error_message(text):
    """The lines of hycloth's own scene-file check, printed once (by the first rank) before PETSc starts."""
    lines = [line for line in text.splitlines() if line.startswith("hycloth: ")]
    assert len(lines) == 1, f"expected one scene error line:\n{text}"
    return lines


def assert_no_output(directory):
    """Nothing was written: neither the requested file, nor its XDMF file, nor the default
    hycloth.h5 in the working directory."""
    written = sorted(p.name for p in directory.rglob("*") if p.suffix in (".h5", ".xmf", ".tmp"))
    assert written == [], f"output written despite the error: {written}"


@pytest.mark.parametrize("case, ranks", rank_params(BAD_VALUES, TWO_RANK_IDS))
def test_bad_value_stops_before_output(tmp_path, case, ranks):
    _, args, option, value = case
    out = tmp_path / "out.h5"
    proc = run_hycloth(SMALL + ["-hc_output", out] + args, ranks=ranks, cwd=tmp_path, check=False)
    output = assert_failed_cleanly(proc)
    message = petsc_error_message(output)
    assert message, f"no PETSc error message in the output:\n{output}"
    assert_names(message, option, value)
    assert not out.exists()
    assert_no_output(tmp_path)


@pytest.mark.parametrize("ranks", [1, 2])
def test_missing_yaml_file_is_named(tmp_path, ranks):
    scene = tmp_path / "no_such_scene.yaml"
    out = tmp_path / "out.h5"
    args = SMALL + ["-hc_output", out, "-options_file_yaml", scene]
    proc = run_hycloth(args, ranks=ranks, cwd=tmp_path, check=False)
    output = assert_failed_cleanly(proc)
    # the scene files are checked before PETSc starts: the message must say which file it could not read
    assert_names(scene_error_message(output), "-options_file_yaml", str(scene), "cannot")
    assert not out.exists()
    assert_no_output(tmp_path)


@pytest.mark.parametrize("ranks", [1, 2])
def test_invalid_yaml_file_is_named(tmp_path, ranks):
    scene = tmp_path / "broken_scene.yaml"
    scene.write_text("hc_dt: [1, 2\n")  # an unclosed flow sequence
    out = tmp_path / "out.h5"
    args = SMALL + ["-hc_output", out, "-options_file_yaml", scene]
    proc = run_hycloth(args, ranks=ranks, cwd=tmp_path, check=False)
    output = assert_failed_cleanly(proc)
    # with a scene file and overrides the user must be told which file is broken, and where
    assert_names(scene_error_message(output), "-options_file_yaml", str(scene), "YAML", "line")
    assert not out.exists()
    assert_no_output(tmp_path)


@pytest.mark.parametrize("ranks", [1, 2])
def test_output_in_missing_directory_is_named(tmp_path, ranks):
    out = tmp_path / "no_such_dir" / "out.h5"
    proc = run_hycloth(SMALL + ["-hc_output", out], ranks=ranks, cwd=tmp_path, check=False)
    output = assert_failed_cleanly(proc)
    assert_names(petsc_error_message(output), "-hc_output", str(out))
    assert not out.parent.exists()  # the program must not have made the directory either
    assert_no_output(tmp_path)


@pytest.mark.parametrize("ranks", [1, 2])
def test_misspelled_option_warns_and_run_completes(tmp_path, ranks):
    out = tmp_path / "out.h5"
    proc = run_hycloth(SMALL + ["-hc_output", out, "-hc_dtt", "0.01"], ranks=ranks, cwd=tmp_path)
    warnings = re.findall(r"WARNING: option -hc_dtt 0\.01 was set but never used", proc.stdout)
    assert len(warnings) == 1, f"expected one warning naming -hc_dtt (once, not per rank):\n{proc.stdout}"
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 1
        assert f.attrs["dt"] == pytest.approx(1e-3)  # the misspelling did not set -hc_dt


def write_scene(tmp_path):
    # PETSc YAML options files name options without the leading dash
    scene = tmp_path / "scene.yaml"
    scene.write_text("hc_nx: 6\nhc_ny: 5\nhc_steps: 3\n")
    return scene


def test_yaml_scene_sets_options(tmp_path):
    out = tmp_path / "out.h5"
    run_hycloth(["-options_file_yaml", write_scene(tmp_path), "-hc_output", out], cwd=tmp_path)
    with h5py.File(out, "r") as f:
        assert f["mesh/rest_position"].shape == (30, 3)  # 6 x 5
        assert f.attrs["particles"] == 30
        assert f.attrs["steps"] == 3
        assert f.attrs["complete"] == 1
        assert "-hc_nx 6" in h5_str(f.attrs["options"])


def test_command_line_overrides_yaml_scene(tmp_path):
    out = tmp_path / "out.h5"
    # PETSc reads options in order: a value after -options_file_yaml replaces the file's
    run_hycloth(["-options_file_yaml", write_scene(tmp_path), "-hc_nx", "7", "-hc_output", out], cwd=tmp_path)
    with h5py.File(out, "r") as f:
        assert f["mesh/rest_position"].shape == (35, 3)  # 7 x 5: nx from the command line
        assert f.attrs["steps"] == 3  # the rest still from the file
