"""A full disk: output or checkpoints with no room from the start or running out of room part way (a
file size limit in each rank, `ulimit -f`, stands in for a small disk: the writes fail the same
way, with EFBIG instead of ENOSPC). Each run must stop with an error naming the file, exit
non-zero, and never leave a file that says it is complete."""
import hashlib

import h5py
import pytest
from hycloth import runs

from conftest import petsc_error_message, run_hycloth

RUN = ["-hc_nx", 16, "-hc_ny", 16, "-hc_steps", 400, "-hc_output_every", 5]


def run_limited(args, ranks, cwd, kbytes):
    """hycloth under mpiexec with every rank's files limited to `kbytes` KiB. SIGXFSZ is ignored,
    so a write past the limit fails (EFBIG) as one on a full disk does (ENOSPC) rather than
    killing the rank. Shared memory between ranks is off: its segments would count too."""
    limited = ["bash", "-c", f"trap '' XFSZ; ulimit -f {kbytes}; exec \"$0\" \"$@\"", runs.executable()]
    return runs.run(args, ranks, cwd, exe=limited, env={"OMPI_MCA_btl": "self,tcp"})


def error_text(proc):
    return " ".join(petsc_error_message(proc.stdout + proc.stderr))


@pytest.mark.parametrize("ranks", [1, 2])
def test_output_on_a_full_disk(tmp_path, ranks):
    """A disk full from the start: 1 KiB per file is room for the file's creation and nothing
    more. (Output onto /dev/full itself, or a link to it, is refused before anything is written,
    as every special file is: tests/test_paths.py.)"""
    proc = run_limited(RUN + ["-hc_output", "out.h5"], ranks, tmp_path, 1)
    assert proc.returncode != 0
    message = error_text(proc)
    assert "out.h5" in message and "disk full" in message, proc.stdout + proc.stderr
    assert not (tmp_path / "out.xmf").exists()  # no companion claiming frames that are not there


@pytest.mark.parametrize("ranks", [1, 2])
def test_output_runs_out_of_room_part_way(tmp_path, ranks):
    """About 100 output steps of 16x16 need some 1.3 MB; the file may grow to 300 KiB."""
    proc = run_limited(RUN + ["-hc_output", "out.h5"], ranks, tmp_path, 300)
    assert proc.returncode != 0
    message = error_text(proc)
    assert "out.h5" in message and "disk full" in message, proc.stdout + proc.stderr
    with h5py.File(tmp_path / "out.h5", "r") as f:
        assert f.attrs["complete"] == 0
        written = sorted(f["steps"])
        assert written[0] == "000000" and len(written) < 400 // 5 + 1
        assert f["steps"][written[0]]["position"].shape == (256, 3)


@pytest.mark.parametrize("ranks", [1, 2])
def test_checkpoint_runs_out_of_room(tmp_path, ranks):
    """A good checkpoint of a 32x32 cloth (about 50 kB) exists; the next run may write 20 KiB
    files only, so its checkpoint cannot be written: the error says so, and the good checkpoint
    is untouched."""
    args = ["-hc_steps", 40, "-hc_output", "none", "-hc_checkpoint", "ck.h5", "-hc_checkpoint_every", 20]
    run_hycloth(args, ranks, tmp_path)
    good = hashlib.sha256((tmp_path / "ck.h5").read_bytes()).hexdigest()
    proc = run_limited(args, ranks, tmp_path, 20)
    assert proc.returncode != 0
    message = error_text(proc)
    assert "ck.h5.tmp" in message and "disk full" in message, proc.stdout + proc.stderr
    assert hashlib.sha256((tmp_path / "ck.h5").read_bytes()).hexdigest() == good
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        assert f.attrs["step"] == 40
