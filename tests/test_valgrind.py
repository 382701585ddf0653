"""Under valgrind (memcheck), a small run and a few rejection paths read no invalid memory, branch
on no uninitialised value and write none to a file (the /stats padding did, at FlushStats). One
rank, an MPI singleton: Open MPI's own start-up stays quiet then, so no suppression file is needed.
Optional: it needs valgrind (apt-get install valgrind), about 8 s a run."""
import shutil

import pytest

from hycloth import runs

from conftest import SMALL, petsc_error_message

pytestmark = pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (apt-get install valgrind)")

ERROR_EXIT = 77  # valgrind's exit status when it found an error
VALGRIND = ["valgrind", "-q", f"--error-exitcode={ERROR_EXIT}", "--track-origins=yes"]
RUN = SMALL[:4] + ["-hc_steps", 10, "-hc_output_every", 5]

# (id, arguments, a word the error message names); None: the run must succeed
CASES = [
    ("run", ["-hc_output", "out.h5", "-hc_checkpoint", "ck.h5"], None),
    ("bad_mesh_line", ["-hc_mesh", "bad.obj"], "bad.obj"),
    ("output_directory_missing", ["-hc_output", "no/such/dir/out.h5"], "no/such/dir/out.h5"),
    ("pin_out_of_range", ["-hc_pin_indices", "64"], "-hc_pin_indices"),
    ("effect_unknown", ["-hc_effects", "gravity,magnetism"], "magnetism"),
    ("restart_missing", ["-hc_restart", "missing.h5"], "missing.h5"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_valgrind_clean(tmp_path, case):
    _, args, word = case
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 4\n")
    result = runs.run(RUN + args, ranks=None, cwd=tmp_path, exe=VALGRIND + [str(runs.executable())], timeout=600)
    report = [line for line in result.stderr.splitlines() if line.startswith("==")]
    assert result.returncode != ERROR_EXIT and not report, "valgrind found errors:\n" + "\n".join(report[:80])
    if word is None:
        assert result.returncode == 0, result.describe()
    else:
        assert result.returncode > 0 and word in " ".join(petsc_error_message(result.text)), result.describe()
