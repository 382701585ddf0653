"""A refused run leaves nothing allocated. Every rejection path the other tests know is run again
here, through their own test functions (their case lists and their checks that the run failed with
its message), with every hycloth run given PETSc's -malloc_debug -malloc_dump: at PetscFinalize
PETSc lists each block still allocated, one "[rank] N bytes Function() at file:line" line each, and
that list must be empty. -malloc_view with a threshold no block reaches prints one line per rank
at the same place, which shows PetscFinalize was reached (a run that aborts prints no list at all)."""
import os
import re

import pytest
from hypothesis import HealthCheck, given, settings

from hycloth import runs

import test_bad_input
import test_blowup
import test_fuzz
import test_mesh_input
import test_restart
import test_scene_keys

CHECK = ["-malloc_debug", "-malloc_dump", "-malloc_view", "-malloc_view_threshold", "1e300"]
LEFT = re.compile(r"^\[\s*\d+\]\s*\d+ bytes \S+\(\) at .*$", re.M)  # PetscMallocDump's line
FINALIZED = re.compile(r"^\[\s*(\d+)\] Maximum memory PetscMalloc\(\)ed", re.M)  # PetscMallocView's first line
# how many examples of each fuzz strategy run here (test_fuzz.py runs 40)
FUZZ_EXAMPLES = int(os.environ.get("HYCLOTH_LEAK_FUZZ_EXAMPLES", "12"))


def ranks_of(result):
    line = result.command
    return int(line[line.index("-n") + 1]) if "-n" in line else 1


class Checked:
    """The runs of one test, each given the leak check."""

    def __init__(self):
        self.runs = []

    def verify(self):
        """Each run reached PetscFinalize on every rank (unless it was refused before PETSc
        started) and left nothing allocated."""
        assert self.runs, "the test ran nothing through hycloth.runs.run"
        for result in self.runs:
            text = result.stdout + result.stderr
            where = f"{' '.join(map(str, result.command))}\n--- exit {result.returncode}\n{text[-1500:]}"
            if result.returncode != 0 and (any(line.startswith("hycloth: ") for line in text.splitlines()) and "PETSC ERROR" not in text
                                           or re.search(r"PETSC ERROR: #\d+ PetscInitialize\(\)", text)):
                continue  # refused before PETSc started: by the scene-file check, or by PetscInitialize's own YAML parser
            assert sorted(set(int(r) for r in FINALIZED.findall(result.stdout))) == list(range(ranks_of(result))), \
                f"PetscFinalize was not reached on every rank:\n{where}"
            left = LEFT.findall(result.stdout)
            assert not left, "left allocated:\n" + "\n".join(left) + f"\n{where}"
        self.runs.clear()


@pytest.fixture
def checked_runs(monkeypatch):
    """Every run through hycloth.runs.run (conftest's run_hycloth and the fuzz runner use it) gets
    the leak check's options; the test calls verify() after its own assertions."""
    checked = Checked()
    real = runs.run

    def run(args=(), *a, **kw):
        result = real(CHECK + [str(x) for x in args], *a, **kw)
        checked.runs.append(result)
        return result

    monkeypatch.setattr(runs, "run", run)
    return checked


def test_the_check_sees_a_leak():
    """The pattern is PETSc 3.18's: a line of its -malloc_dump report (seen here before the fix
    of obj.c) matches, the lines of -malloc_view do not."""
    dump = "[ 0] 24576 bytes ParseVertex() at /work/src/model/obj.c:158\n[ 1] 16 bytes PetscStrallocpy() at ./src/sys/utils/str.c:94\n"
    view = "[0] Maximum memory PetscMalloc()ed 148224 maximum size of entire process 35909632\n[0] Memory usage sorted by function\n"
    assert len(LEFT.findall(dump)) == 2 and not LEFT.findall(view)
    assert FINALIZED.findall(view) == ["0"]


@pytest.mark.parametrize("case, ranks", test_bad_input.rank_params(test_bad_input.BAD_VALUES, test_bad_input.TWO_RANK_IDS))
def test_bad_value(tmp_path, checked_runs, case, ranks):
    test_bad_input.test_bad_value_stops_before_output(tmp_path, case, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 2])
def test_output_in_missing_directory(tmp_path, checked_runs, ranks):
    test_bad_input.test_output_in_missing_directory_is_named(tmp_path, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 2])
def test_bad_scene_file(tmp_path, checked_runs, ranks):
    test_bad_input.test_missing_yaml_file_is_named(tmp_path, ranks)
    test_bad_input.test_invalid_yaml_file_is_named(tmp_path, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 2])
def test_unknown_scene_key(tmp_path, checked_runs, ranks):
    test_scene_keys.test_unknown_key_is_an_error_with_a_hint(tmp_path, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("case, ranks", test_mesh_input.case_params())
def test_bad_mesh_file(tmp_path, checked_runs, case, ranks):
    test_mesh_input.test_bad_file_is_rejected(tmp_path, case, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 3])
@pytest.mark.parametrize("text", ["", test_mesh_input.HEAD], ids=["no_bytes", "comments_only"])
def test_empty_mesh_file(tmp_path, checked_runs, text, ranks):
    test_mesh_input.test_empty_file_is_rejected(tmp_path, text, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 2])
def test_missing_mesh_file(tmp_path, checked_runs, ranks):
    test_mesh_input.test_missing_file_is_named(tmp_path, ranks)
    checked_runs.verify()


@pytest.mark.parametrize("case", test_mesh_input.BAD_OPTIONS, ids=[c[0] for c in test_mesh_input.BAD_OPTIONS])
def test_bad_option_with_a_mesh(tmp_path, checked_runs, case):
    test_mesh_input.test_bad_option_with_a_mesh(tmp_path, case)
    test_mesh_input.test_mesh_option_needs_a_file_name(tmp_path)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("case", list(test_restart.BAD_RESTARTS))
def test_bad_restart(tmp_path, checked_runs, case, ranks):
    test_restart.test_bad_restart_is_refused_and_touches_nothing(tmp_path, case, ranks)
    checked_runs.verify()


def test_failed_checkpoint(tmp_path, checked_runs):
    test_restart.test_failed_checkpoint_keeps_the_last_good_one(tmp_path)
    checked_runs.verify()


@pytest.mark.parametrize("ranks", [1, 2])
def test_blowup_mid_run(tmp_path, checked_runs, ranks):
    """A run that fails mid-way (a blow-up, with an output file open) frees everything too."""
    test_blowup.test_explicit_blowup_names_the_particle_and_a_safe_step(tmp_path, ranks)
    checked_runs.verify()


# the fuzz tests' own strategies and checks, fewer examples
FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# A value PETSc itself cannot parse (-hc_origin 1,x,0) used to raise inside PETSc's parser, between
# PetscOptionsBegin and PetscOptionsEnd, and leak PETSc's block (its title and a token); the option
# helpers (src/options.c) now refuse it before PETSc parses it and raise after PetscOptionsEnd


def test_unparsable_value(tmp_path, checked_runs):
    proc = runs.run(test_bad_input.SMALL + ["-hc_origin", "1,x,0", "-hc_output", "none"], ranks=1, cwd=tmp_path)
    assert proc.returncode != 0 and "-hc_origin" in " ".join(runs.petsc_error_message(proc.text))
    checked_runs.verify()


@FUZZ
@given(scene=test_fuzz.scenes)
def test_fuzzed_scene_values(tmp_path, checked_runs, scene):
    test_fuzz.test_fuzzed_scene_values.hypothesis.inner_test(tmp_path, scene)
    checked_runs.verify()


@FUZZ
@given(text=test_fuzz.yaml_junk)
def test_fuzzed_scene_text(tmp_path, checked_runs, text):
    test_fuzz.test_fuzzed_scene_text.hypothesis.inner_test(tmp_path, text)
    checked_runs.verify()


@FUZZ
@given(text=test_fuzz.obj_files, pins=test_fuzz.st.sampled_from([[], ["-hc_pin_indices", "0,2"], ["-hc_pin_indices", "0,50"]]))
def test_fuzzed_mesh_files(tmp_path, checked_runs, text, pins):
    test_fuzz.test_fuzzed_mesh_files.hypothesis.inner_test(tmp_path, text, pins)
    checked_runs.verify()


@FUZZ
@given(data=test_fuzz.st.binary(max_size=400))
def test_fuzzed_mesh_bytes(tmp_path, checked_runs, data):
    test_fuzz.test_fuzzed_mesh_bytes.hypothesis.inner_test(tmp_path, data)
    checked_runs.verify()
