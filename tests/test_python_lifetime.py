"""What a hycloth.Cloth hands out outlives it: a KSP, PC, Mat, Vec or NumPy array kept after
destroy(), after the cloth is collected, after the matrix is replaced, or until the interpreter
exits, is still the same valid PETSc object (it holds its own reference); and a destroyed cloth,
or one whose set-up failed, raises RuntimeError from every method instead of calling the
library. Each case runs in its own process (tests/lifetime_driver.py), so a crash fails its test."""
import json
import re
from pathlib import Path

import pytest
from hycloth import runs

PYTHON = runs.PYTHON
DRIVER = Path(__file__).resolve().parent / "lifetime_driver.py"

# a step of 2 ms: some springs go implicit from step 3 and the implicit set changes at once;
# rtol 1e-10 so the KSP's own solve is a real one
SCENE = {"hc_nx": 6, "hc_ny": 6, "hc_dt": 2e-3, "hc_output": "none", "ksp_rtol": 1e-10}
STEPS = 8
KEPT = ["ksp", "matrix", "positions", "velocities", "pc", "operator"]
CRASH = re.compile(r"SEGV|Segmentation|MPI_ABORT|Caught signal|core dumped", re.IGNORECASE)
MALLOC_DUMP = re.compile(r"^\[\s*\d+\]\s*\d+ bytes \S+\(\)", re.MULTILINE)


def drive(tmp_path, case, arguments, ranks=1, petsc_args=()):
    """Runs one case; asserts it exited cleanly; returns (its result, its output)."""
    spec, out = tmp_path / "args.json", tmp_path / "result.json"
    spec.write_text(json.dumps(arguments))
    proc = runs.run([DRIVER, case, spec, out, *petsc_args], ranks, cwd=tmp_path, exe=[PYTHON])
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0 and not CRASH.search(text), f"{case} exited {proc.returncode}\n{text}"
    return json.loads(out.read_text()), text


@pytest.mark.parametrize("end", ["destroy", "with", "collect"])
def test_kept_objects_stay_valid_after_the_cloth_ends(tmp_path, end):
    got, _ = drive(tmp_path, "kept_after_end", {"options": SCENE, "steps": STEPS, "end": end})
    before = got["before"]
    assert sorted(before) == sorted(KEPT)
    # the objects were real ones: the KSP solved, on the cloth's matrix, a state that had moved
    assert before["ksp"]["type"] == "richardson" and before["ksp"]["pc"] == "sor" and before["ksp"]["reason"] > 0
    assert before["ksp"]["iterations"] > 0 and before["ksp"]["solution"] > 0
    assert got["operator_is_matrix"] and before["matrix"]["size"][0] > 0 and before["matrix"]["norm"] > 0
    assert before["positions"]["size"] == 3 * 36 and before["velocities"]["norm"] > 0
    assert "KSP Object" in before["ksp"]["view"] and "Mat Object" in before["matrix"]["view"]
    # after the end, and after the cloth object is collected: every use gives the same answer
    # (type, sizes, norms, the KSP's solve, the view's text)
    stages = ["collected"] if end == "collect" else ["ended", "collected"]
    for stage in stages:
        for name in KEPT:
            assert got[stage][name] == before[name], f"{name} {stage}"
    if end != "collect":
        assert not got["cloth_alive"]
        # the cloth's references are gone; what is left is the caller's: the KSP only its own,
        # the positions the Vec's and one per NumPy array over it (getArray, array_r)
        assert got["refcounts_ended"]["ksp"] == 1
        assert got["refcounts_ended"]["positions"] == 3 and got["refcounts_ended"]["velocities"] == 2
        assert got["warnings"] == []
    else:
        assert got["warnings"] == ["ResourceWarning"]  # collected undestroyed: said so
    # arrays over the Vecs' memory keep it: the same values after the Vecs are dropped too and
    # new Vecs are made over whatever was freed
    assert got["arrays_collected"] == got["arrays_before"]
    assert got["arrays_without_vecs"] == got["arrays_before"]
    assert got["arrays_before"]["positions.getArray"][0] == [3 * 36]
    assert got["arrays_before"]["get_positions"][0] == [36, 3]


def test_a_replaced_matrix_kept_is_the_old_system(tmp_path):
    got, _ = drive(tmp_path, "matrix_replaced", {"options": SCENE, "max_steps": 60})
    assert "replaced_at" in got, "the scene should replace the matrix"
    assert got["replaced_at"] > got["first_step"]
    assert got["first_before"]["size"] != got["second_before"]["size"]  # another implicit set
    # the old one is unchanged, and no longer the cloth's; the KSP solves with the new one
    assert got["first_after_replace"] == got["first_before"]
    assert not got["cloth_matrix_is_first"] and got["cloth_matrix_is_second"] and got["ksp_operator_is_second"]
    # both survive destroy()
    assert got["first_after_destroy"] == got["first_before"]
    assert got["second_after_destroy"] == got["second_before"]


def test_every_method_of_a_destroyed_cloth_raises(tmp_path):
    got, _ = drive(tmp_path, "unusable", {"options": {**SCENE, "hc_steps": 3}, "how": "destroyed"})
    for calls in ("calls", "calls_after_destroy"):  # after destroy(), and after destroying it twice more
        assert len(got[calls]) == 19
        for name, (raised, message) in got[calls].items():
            assert raised == "RuntimeError" and "destroyed" in message, (calls, name, raised, message)
    assert got["repr"] == got["repr_after_destroy"] == "<hycloth.Cloth (destroyed)>"


def test_a_cloth_whose_set_up_failed_raises_and_leaks_nothing(tmp_path):
    # ClothSetUp fails after building the mesh, the partition and the solver; running it again
    # would build them again over the first ones (237 blocks leaked, measured before the fix)
    got, text = drive(tmp_path, "unusable", {"options": {**SCENE, "hc_restart": "missing.h5"}, "how": "failed"},
                      petsc_args=["-malloc_debug", "-malloc_dump"])
    assert "-hc_restart missing.h5" in got["setup_error"]
    for name, (raised, message) in got["calls"].items():
        assert raised == "RuntimeError" and "set-up failed" in message and "-hc_restart missing.h5" in message, name
    assert got["repr"] == "<hycloth.Cloth (set-up failed)>"
    for name, (raised, message) in got["calls_after_destroy"].items():
        assert raised == "RuntimeError" and "destroyed" in message, name
    assert not MALLOC_DUMP.findall(text)


@pytest.mark.parametrize("ranks", [1, 2], ids=["1rank", "2ranks"])
def test_objects_kept_until_exit_after_destroy(tmp_path, ranks):
    # PETSc is finalized at exit with them still referenced: no crash, and (under -malloc_dump)
    # every one freed
    _, text = drive(tmp_path, "kept_until_exit", {"options": SCENE, "steps": STEPS, "destroy": True}, ranks=ranks,
                    petsc_args=["-malloc_debug", "-malloc_dump"])
    assert not MALLOC_DUMP.findall(text)


@pytest.mark.parametrize("ranks", [1, 2], ids=["1rank", "2ranks"])
def test_objects_kept_until_exit_with_the_cloth_never_destroyed(tmp_path, ranks):
    _, text = drive(tmp_path, "kept_until_exit", {"options": SCENE, "steps": STEPS, "destroy": False}, ranks=ranks,
                    petsc_args=["-malloc_debug", "-malloc_dump"])
    assert MALLOC_DUMP.findall(text)  # the cloth itself leaks, as it should when never destroyed


def test_kept_objects_at_two_ranks(tmp_path):
    got, _ = drive(tmp_path, "kept_after_end", {"options": SCENE, "steps": STEPS, "end": "destroy"}, ranks=2)
    for name in KEPT:
        assert got["ended"][name] == got["before"][name] == got["collected"][name], name
    assert got["before"]["ksp"]["reason"] > 0 and "2 MPI processes" in got["before"]["ksp"]["view"]
    assert got["before"]["positions"]["size"] == 3 * 36 and got["before"]["positions"]["local"] < 3 * 36
    assert got["arrays_without_vecs"] == got["arrays_before"]
    assert got["arrays_before"]["get_velocities(gather)"][0] == [36, 3]  # gathered on rank 0


def test_the_state_accessors_refuse_before_set_up(tmp_path):
    got, _ = drive(tmp_path, "state_before_set_up", {"options": SCENE})
    for name in ("positions", "velocities", "natural_positions", "natural_velocities"):
        raised, message = got[name]
        assert raised == "Error" and "Call ClothSetUp first" in message, name
    assert got["ksp"] is None
