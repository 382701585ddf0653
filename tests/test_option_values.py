"""An option's text is checked before PETSc parses it (src/options.c): an option given without a
value, a number that does not parse, an integer that does not fit, a word that is not one of its
choices are errors naming the option and the value as given (and, from a scene file, the file and
the line), on the command line, in YAML and from Python; nothing is written. A bare flag is true,
as in PETSc. Scene files that PETSc would read silently wrong (a key given twice, an hc_ key
holding a mapping, more than one document, a list for a scene) are refused with the line."""
import subprocess
import sys

import pytest
from hycloth import runs

from conftest import run_hycloth

SMALL = ["-hc_nx", "6", "-hc_ny", "6", "-hc_steps", "3"]
# a scene that reads every option: every effect, one region
EVERYTHING = ["-hc_effects", "gravity,drag,wind,plane,sphere,box", "-hc_regions", "1", "-hc_region1_rect", "0,1,0,1"]


def options_that_take_a_value():
    """Every hc_ option -help lists for EVERYTHING, but the flags (a bare flag is true)"""
    listed = runs.help_options(EVERYTHING + ["-hc_output", "none"])
    return sorted(name for name, o in listed.items()
                  if name.startswith("hc_") and o.default not in ("TRUE", "FALSE"))


def refused(tmp_path, args, ranks=1):
    """Runs, asserts a non-zero exit and no output file; returns the error text on one line"""
    out = tmp_path / "o.h5"
    result = run_hycloth(SMALL + ["-hc_output", out] + [str(a) for a in args], ranks=ranks, cwd=tmp_path, check=False)
    assert result.returncode != 0, f"{args} ran: {result.text[-2000:]}"
    assert not out.exists(), f"{args} wrote {out}"
    return " ".join(result.error_message + [l for l in result.text.splitlines() if l.startswith("hycloth: ")])


def test_every_option_is_listed():
    names = options_that_take_a_value()
    # the enumeration is what the next test relies on: it must see the options of every part
    for expected in ("hc_integrator", "hc_nx", "hc_dt", "hc_output", "hc_effects", "hc_gravity", "hc_pin_indices",
                     "hc_contact", "hc_ksp_fail", "hc_wind_velocity", "hc_sphere_radius", "hc_region1_rect"):
        assert expected in names


@pytest.mark.parametrize("name", options_that_take_a_value())
def test_option_without_value_is_refused(tmp_path, name):
    # last on the line, so that it overrides EVERYTHING's value of the same option
    message = refused(tmp_path, EVERYTHING + [f"-{name}"])
    assert f"-{name} needs a value" in message, message


@pytest.mark.parametrize("args", [["-hc_output", ""], ["-hc_output", "-weird.h5"], ["-hc_checkpoint", ""],
                                  ["-hc_integrator", "-hc_view"]], ids=["empty", "dash", "checkpoint", "flag_after"])
def test_empty_or_swallowed_value_is_refused(tmp_path, args):
    message = refused(tmp_path, args)
    assert f"{args[0]} needs a value" in message, message


def test_bare_flag_is_true(tmp_path):
    result = run_hycloth(SMALL + ["-hc_output", "none", "-hc_view"], cwd=tmp_path)
    assert "integrator hybrid" in result.stdout


@pytest.mark.parametrize("args,shown", [
    (["-hc_steps", "4294967301"], "-hc_steps 4294967301 is out of range"),
    (["-hc_steps", "2147483648"], "-hc_steps 2147483648 is out of range"),
    (["-hc_nx", "4294967302"], "-hc_nx 4294967302 is out of range"),
    (["-hc_nx", "-2147483649"], "-hc_nx -2147483649 is out of range"),
    (["-hc_output_every", "99999999999999999999999"], "-hc_output_every 99999999999999999999999 is out of range"),
    (["-hc_pin_indices", "0,4294967296"], "-hc_pin_indices 4294967296 is out of range"),
    (["-hc_nx", "6.5"], "-hc_nx must be an integer, not '6.5'"),
    (["-hc_dt", "abc"], "-hc_dt must be a number, not 'abc'"),
    (["-hc_dt", "1e-3s"], "-hc_dt must be a number, not '1e-3s'"),
    (["-hc_gravity", "0,x,-9.81"], "-hc_gravity must be a number, not 'x'"),
    (["-hc_pin_indices", "1,a"], "-hc_pin_indices must be an integer, not 'a'"),
    (["-hc_monitor", "maybe"], "-hc_monitor takes true or false"),
    (["-hc_contact", "glue"], "-hc_contact must be one of project, solve; not 'glue'"),
    (["-hc_integrator", "leapfrog"], "-hc_integrator must be one of explicit, rk4, implicit, hybrid, bdf2, hybrid_bdf2; not 'leapfrog'"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_value_that_does_not_fit_is_refused(tmp_path, args, shown):
    message = refused(tmp_path, args)
    assert shown in message, message


def test_in_range_integer_and_flag_words_still_run(tmp_path):
    result = run_hycloth(["-hc_nx", "+6", "-hc_ny", "6", "-hc_steps", "2147483647", "-hc_output", "none",
                          "-hc_monitor", "no", "-hc_view", "YES", "-hc_contact", "SOLVE", "-ksp_max_it", "3",
                          "-help", "intro"], cwd=tmp_path, check=False)
    # -help intro stops before the run: what matters is that nothing was refused
    assert "PETSC ERROR" not in result.text, result.text[-2000:]


def test_refused_at_two_ranks(tmp_path):
    message = refused(tmp_path, ["-hc_steps", "4294967301"], ranks=2)
    assert "-hc_steps 4294967301 is out of range" in message


# ---- YAML scene files

@pytest.mark.parametrize("text,shown", [
    ("hc_integrator:\n", "-hc_integrator needs a value (a name) (-options_file_yaml {scene}, line 1)"),
    ("hc_dt: 0.001\nhc_output:\n", "-hc_output needs a value (a non-empty text) (-options_file_yaml {scene}, line 2)"),
    ("hc_nx: 4294967302\n", "-hc_nx 4294967302 is out of range"),
    ("hc_dt: [1, 2]\n", "-hc_dt must be a number, not '1,2' (-options_file_yaml {scene}, line 1)"),
    ("hc_monitor: maybe\n", "-hc_monitor takes true or false"),
    ("hc_gravity:\n  - 0\n  - x\n  - 1\n", "-hc_gravity must be a number, not 'x' (-options_file_yaml {scene}, line 1)"),
    ("hc_dt: {a: 1}\n", "-options_file_yaml {scene}: line 1: key 'hc_dt' holds a mapping"),
    ("hc_dt: 0.001\nhc_ks: 30\nhc_dt: 0.002\n", "-options_file_yaml {scene}: line 3: key 'hc_dt' is given twice (first at line 1)"),
    ("- hc_dt\n- 1\n", "-options_file_yaml {scene}: line 1: the scene is a list"),
    ("hc_dt\n", "-options_file_yaml {scene}: line 1: the scene is a single value"),
    ("hc_dt: 0.001\n---\nhc_dt: 0.002\n", "-options_file_yaml {scene}: line 2: a second YAML document"),
    ("? [a, b]\n: 1\n", "-options_file_yaml {scene}: line 1: a key must be a name, not a list"),
    ("\ufeff\x00hc_dt: 1\n", "-options_file_yaml {scene}: not valid YAML"),
], ids=["bare", "bare_output", "wrap", "list_for_number", "bool_word", "block_list", "mapping", "twice", "list_scene",
        "scalar_scene", "two_documents", "list_key", "bom_nul"])
def test_scene_file_problem_names_file_and_line(tmp_path, text, shown):
    scene = tmp_path / "scene.yaml"
    scene.write_bytes(text.encode("utf-8"))
    message = refused(tmp_path, ["-options_file_yaml", scene])
    assert shown.format(scene=scene) in message, message


def test_command_line_value_is_not_blamed_on_the_scene(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("hc_dt: 0.001\n")
    message = refused(tmp_path, ["-options_file_yaml", scene, "-hc_dt", "abc"])
    assert "-hc_dt must be a number, not 'abc'" in message and "line" not in message, message


def test_scene_values_that_are_fine_still_run(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("hc_gravity: [0, 0, -9.81]\nhc_monitor: yes\nhc_integrator: implicit\n")
    run_hycloth(SMALL + ["-options_file_yaml", scene, "-hc_output", "none"], cwd=tmp_path)


# ---- Python

@pytest.mark.parametrize("options,shown", [
    ({"hc_integrator": None}, "-hc_integrator needs a value"),
    ({"hc_output": ""}, "-hc_output needs a value"),
    ({"hc_steps": 2**32 + 5}, "-hc_steps 4294967301 is out of range"),
    ({"hc_dt": "abc"}, "-hc_dt must be a number, not 'abc'"),
], ids=["none", "empty_output", "wrap", "word"])
def test_python_options_are_checked_alike(tmp_path, options, shown):
    # in a process of its own: MPI started in pytest's process would leave its environment to the
    # mpiexec runs of later tests
    script = ("import hycloth\n"
              f"try:\n    hycloth.Cloth(options={{'hc_nx': 6, 'hc_ny': 6, 'hc_steps': 2, **{options!r}}}).destroy()\n"
              "except hycloth.Error as e:\n    print('refused:', e)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "refused:" in proc.stdout and shown in proc.stdout, proc.stdout + proc.stderr[-2000:]
    assert not list(tmp_path.iterdir()), "a refused cloth wrote a file"
