"""What a run writes must spare what it reads and special files (src/io/paths.c): an -hc_output
or -hc_checkpoint file (or the output's XDMF companion, or a temporary name) that is one of the
run's inputs, the same file as another of its outputs, or an existing file that is not a regular
one (a FIFO, a directory, a device, a symbolic link) is refused before anything is created. Each
refusal: a non-zero exit, a message naming the option and the path, every file in the directory
byte for byte as before (inputs by SHA-256), no new file; at 1 and 2 ranks."""
import hashlib
import os
import shutil
import stat

import h5py
import pytest

from conftest import REPO, SMALL, petsc_error_message, run_hycloth

MESH = REPO / "meshes" / "square_quad.obj"
SCENE_TEXT = "hc_nx: 6\nhc_ny: 6\nhc_steps: 10\nhc_output_every: 5\n"


def digests(directory):
    """Every entry of the directory: a regular file by its SHA-256, anything else by its kind."""
    result = {}
    for p in sorted(directory.iterdir()):
        mode = os.lstat(p).st_mode
        if stat.S_ISLNK(mode):
            result[p.name] = "link to " + os.readlink(p)
        elif stat.S_ISREG(mode):
            result[p.name] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            result[p.name] = stat.S_IFMT(mode)
    return result


def prepare(d):
    """The inputs of the cases: a mesh, a scene file, an options file, links to them, a FIFO and a
    directory"""
    shutil.copy(MESH, d / "m.obj")
    shutil.copy(MESH, d / "m.xmf")  # a mesh whose name is an output's XDMF companion
    shutil.copy(MESH, d / "ck.h5.tmp")  # ... or a checkpoint's temporary name
    (d / "s.yaml").write_text(SCENE_TEXT)
    (d / "opts.txt").write_text("-hc_nx 6\n-hc_ny 6\n")
    (d / "sub").mkdir()
    (d / "link.obj").symlink_to("m.obj")
    (d / "full.h5").symlink_to("/dev/full")
    os.link(d / "m.obj", d / "hard.obj")
    os.mkfifo(d / "fifo")


# (id, arguments, the option and the path the message must name, why)
CASES = [
    ("mesh as output", ["-hc_mesh", "m.obj", "-hc_output", "m.obj"], "-hc_output m.obj", "-hc_mesh m.obj"),
    ("mesh through .. as output", ["-hc_mesh", "m.obj", "-hc_output", "sub/../m.obj"], "-hc_output sub/../m.obj", "-hc_mesh m.obj"),
    ("hard link to the mesh as output", ["-hc_mesh", "m.obj", "-hc_output", "hard.obj"], "-hc_output hard.obj", "-hc_mesh m.obj"),
    ("mesh as checkpoint", ["-hc_mesh", "m.obj", "-hc_output", "none", "-hc_checkpoint", "./m.obj"], "-hc_checkpoint ./m.obj", "-hc_mesh m.obj"),
    ("scene file as output", ["-options_file_yaml", "s.yaml", "-hc_output", "s.yaml"], "-hc_output s.yaml", "-options_file_yaml s.yaml"),
    ("scene file as checkpoint", ["-options_file_yaml", "s.yaml", "-hc_checkpoint", "s.yaml"], "-hc_checkpoint s.yaml", "-options_file_yaml s.yaml"),
    ("options file as output", ["-options_file", "opts.txt", "-hc_output", "opts.txt"], "-hc_output opts.txt", "-options_file opts.txt"),
    ("XDMF companion is the mesh", ["-hc_mesh", "m.xmf", "-hc_output", "m.h5"], "XDMF file m.xmf", "-hc_mesh m.xmf"),
    ("checkpoint's temporary file is the mesh", ["-hc_mesh", "ck.h5.tmp", "-hc_output", "none", "-hc_checkpoint", "ck.h5"],
     "-hc_checkpoint ck.h5's temporary file ck.h5.tmp", "-hc_mesh ck.h5.tmp"),
    ("checkpoint is the output", ["-hc_output", "out.h5", "-hc_checkpoint", "./out.h5"], "-hc_checkpoint ./out.h5", "-hc_output out.h5"),
    ("checkpoint is the XDMF companion", ["-hc_output", "out.h5", "-hc_checkpoint", "out.xmf"], "-hc_checkpoint out.xmf", "XDMF file out.xmf"),
    ("output is the checkpoint's temporary file", ["-hc_output", "ck2.h5.tmp", "-hc_checkpoint", "ck2.h5"], "temporary file ck2.h5.tmp", "-hc_output ck2.h5.tmp"),
    ("symbolic link to the mesh as output", ["-hc_mesh", "m.obj", "-hc_output", "link.obj"], "-hc_output link.obj", "a symbolic link"),
    ("symbolic link to the mesh as checkpoint", ["-hc_mesh", "m.obj", "-hc_output", "none", "-hc_checkpoint", "link.obj"], "-hc_checkpoint link.obj",
     "a symbolic link"),
    ("symbolic link to /dev/full as output", ["-hc_output", "full.h5"], "-hc_output full.h5", "a symbolic link"),
    ("FIFO as output", ["-hc_output", "fifo"], "-hc_output fifo", "a FIFO"),
    ("FIFO as checkpoint", ["-hc_output", "none", "-hc_checkpoint", "fifo"], "-hc_checkpoint fifo", "a FIFO"),
    ("directory as output", ["-hc_output", "sub"], "-hc_output sub", "a directory"),
    ("directory as checkpoint", ["-hc_checkpoint", "sub"], "-hc_checkpoint sub", "a directory"),
    ("/dev/full as output", ["-hc_output", "/dev/full"], "-hc_output /dev/full", "a character device"),
    ("/dev/full as checkpoint", ["-hc_output", "none", "-hc_checkpoint", "/dev/full"], "-hc_checkpoint /dev/full", "a character device"),
]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_output_that_would_destroy_an_input_or_a_special_file_is_refused(tmp_path, case, ranks):
    _, args, names, why = case
    prepare(tmp_path)
    before = digests(tmp_path)
    full = os.stat("/dev/full")
    proc = run_hycloth(["-hc_steps", 10] + args, ranks=ranks, cwd=tmp_path, check=False)
    text = proc.stdout + proc.stderr
    assert proc.returncode > 0 and "signal" not in text, text
    message = " ".join(petsc_error_message(text))
    assert names in message and why in message, text
    # the inputs untouched, nothing created (no file that could look complete)
    assert digests(tmp_path) == before
    # the device node is still the device (as root, a rename over it would have replaced it)
    now = os.stat("/dev/full")
    assert stat.S_ISCHR(now.st_mode) and now.st_rdev == full.st_rdev and now.st_ino == full.st_ino


@pytest.mark.parametrize("ranks", [1, 2])
def test_restart_from_the_checkpoint_file_itself_still_works(tmp_path, ranks):
    """The resubmission idiom of the README: -hc_restart names the -hc_checkpoint file (here
    through another spelling of the same path), which is read at set-up and then replaced."""
    args = SMALL + ["-hc_output", "out.h5", "-hc_output_every", 5, "-hc_checkpoint", "ck.h5"]
    run_hycloth(args, ranks=ranks, cwd=tmp_path)
    (tmp_path / "sub").mkdir()
    run_hycloth(SMALL[:-1] + [40] + args[len(SMALL):] + ["-hc_restart", "sub/../ck.h5"], ranks=ranks, cwd=tmp_path)
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        assert f.attrs["step"] == 40
    with h5py.File(tmp_path / "out.h5", "r") as f:
        assert f.attrs["complete"] == 1 and "000040" in f["steps"]


def test_an_existing_regular_output_file_is_overwritten(tmp_path):
    """The rule refuses only inputs and special files: an old output of the same name is replaced."""
    (tmp_path / "out.h5").write_bytes(b"an old file")
    run_hycloth(SMALL + ["-hc_output", "out.h5"], cwd=tmp_path)
    with h5py.File(tmp_path / "out.h5", "r") as f:
        assert f.attrs["complete"] == 1
