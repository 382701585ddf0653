"""Damaged result files: an output file with bytes flipped, a block zeroed, or cut short, and a
damaged checkpoint. Every reader (hycloth.open and every step read through it, `python -m hycloth
info` and `render`, `-hc_restart`) must either give exactly what the undamaged file gives, or stop
with an error that names the file: ResultsError from Python, one line and a non-zero exit from
the command line, no traceback. The checksums (attribute crc32 of every dataset, HDF5's own on
its metadata; docs/output.md) are what turns silent damage into such an error."""
import os
import random
import subprocess
import sys
import zlib

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import hycloth
from hycloth.__main__ import main as hycloth_main

from conftest import petsc_error_message, run_hycloth

RUN = ["-hc_nx", 6, "-hc_ny", 6, "-hc_steps", 5, "-hc_output_every", 1]
# 30 output steps: more links and attributes than HDF5 keeps in an object header by default (8), and
# enough data that the middle of the file is data, not the room left in /stats's chunk
LONG_RUN = ["-hc_nx", 6, "-hc_ny", 6, "-hc_steps", 60, "-hc_output_every", 2]
SEEDS = range(6)
PYTHON = [sys.executable, "-m", "hycloth"]
TESTS = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = int(os.environ.get("HYCLOTH_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(scope="module", params=[1, 2], ids=["1rank", "2ranks"])
def written(request, tmp_path_factory):
    """A small run's output and checkpoint, and what the undamaged output reads as."""
    tmp = tmp_path_factory.mktemp(f"damaged{request.param}")
    run_hycloth(RUN + ["-hc_output", tmp / "run.h5", "-hc_checkpoint", tmp / "ck.h5"], ranks=request.param, cwd=tmp)
    return request.param, tmp / "run.h5", tmp / "ck.h5", contents(tmp / "run.h5")


@pytest.fixture(scope="module", params=[1, 2], ids=["1rank", "2ranks"])
def long_written(request, tmp_path_factory):
    """A run of 30 output steps"""
    tmp = tmp_path_factory.mktemp(f"long{request.param}")
    run_hycloth(LONG_RUN + ["-hc_output", tmp / "run.h5"], ranks=request.param, cwd=tmp)
    return tmp / "run.h5"


class Contents(dict):
    """{what: bytes}, shown short in a failure report."""

    def __repr__(self):
        return f"<{len(self)} items: {', '.join(list(self)[:4])}, ...>"


def contents(path):
    """Everything hycloth.open reads from a file, as {what: bytes}: the root attributes, the mesh,
    the stats, the colliders, and every output step's time and fields."""
    found = Contents()
    with hycloth.open(path) as run:
        found["attrs"] = repr(sorted(run.attrs.items())).encode()
        for name in ("rest_position", "mass", "springs", "spring_family", "faces", "pinned"):
            found[f"mesh/{name}"] = getattr(run.mesh, name).tobytes()
        found["stats"] = run.stats.tobytes()
        found["colliders"] = repr(run.colliders).encode()
        for step in run.steps:
            found[f"{step}/time"] = repr(run.time(step)).encode()
            found[f"{step}/position"] = run.positions(step).tobytes()
            found[f"{step}/velocity"] = run.velocities(step).tobytes()
            for field in ("rank", "implicit", "kappa"):
                found[f"{step}/{field}"] = run.step_field(field, step).tobytes()
    return found


def assert_reads_same_or_refused(path, expected):
    """The verdict every damaged file must meet through hycloth.open; True if it was refused."""
    try:
        found = contents(path)
    except hycloth.ResultsError as e:
        assert str(path) in str(e), f"the error does not name the file: {e}"
        return True
    assert found.keys() == expected.keys()
    for what in expected:
        assert found[what] == expected[what], f"{path} read as valid, but {what} differs from the undamaged file's"
    return False


def cli(capsys, *args):
    """python -m hycloth ARGS in this process: (exit status, stdout, stderr). An exception that
    escaped main() (what would be a traceback) fails the test."""
    status = hycloth_main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err


def assert_cli_same_or_refused(capsys, path, original, tmp_path):
    """info and render of a damaged copy: the undamaged file's output, or one error line naming it."""
    status, out, err = cli(capsys, "info", path)
    if status == 0:
        _, expected, _ = cli(capsys, "info", original)
        assert out == expected.replace(str(original), str(path))
    else:
        assert status == 1 and str(path) in err and len(err.strip().splitlines()) == 1, err
    picture = tmp_path / "frame.png"
    picture.unlink(missing_ok=True)
    status, out, err = cli(capsys, "render", path, "-o", picture, "--size", "160x120")
    if status == 0:
        assert picture.stat().st_size > 0
    else:
        assert status == 1 and str(path) in err and len(err.strip().splitlines()) == 1, err
        assert not picture.exists()


def flipped(data, seed):
    """About 200 bytes flipped, in bursts at four offsets and scattered, seeded."""
    rng, data = random.Random(seed), bytearray(data)
    for _ in range(4):
        start = rng.randrange(len(data) - 40)
        for i in range(start, start + 40):
            data[i] ^= rng.randrange(1, 256)
    for _ in range(40):
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    return bytes(data)


def zeroed_middle(data):
    middle = len(data) // 2
    return data[:middle - 4096] + bytes(8192) + data[middle + 4096:]


def damaged_copies(source, tmp_path):
    """(name, path) of each damaged copy of the file: flipped bytes at several seeds, 8 KB zeroed
    in the middle, cut to half and short by 1 KB."""
    data = source.read_bytes()
    cases = {f"flipped{seed}": flipped(data, seed) for seed in SEEDS}
    cases["zeroed_middle"] = zeroed_middle(data)
    cases["truncated_half"] = data[:len(data) // 2]
    cases["truncated_1k"] = data[:-1024]
    for name, damaged in cases.items():
        path = tmp_path / f"{name}.h5"
        path.write_bytes(damaged)
        yield name, path


def test_damaged_output_reads_the_same_or_is_refused(written, tmp_path):
    _, out, _, expected = written
    refused = {name: assert_reads_same_or_refused(path, expected) for name, path in damaged_copies(out, tmp_path)}
    # a file cut short cannot read as whole, and 200 flipped bytes of a 40 KB file always hit something
    assert all(refused[name] for name in ("truncated_half", "truncated_1k")), refused
    assert all(refused[f"flipped{seed}"] for seed in SEEDS), refused


def test_damaged_output_through_info_and_render(written, tmp_path, capsys):
    _, out, _, _ = written
    for _, path in damaged_copies(out, tmp_path):
        assert_cli_same_or_refused(capsys, path, out, tmp_path)


def test_a_zeroed_block_is_refused(long_written, tmp_path, capsys):
    """The issue's case: 8 KB zeroed in the middle read as valid, and info reported a final energy
    of 0."""
    out = long_written
    data = out.read_bytes()
    middle = data[len(data) // 2 - 4096:len(data) // 2 + 4096]
    assert any(middle), "the middle of the file holds nothing: the case would test nothing"
    path = tmp_path / "zeroed.h5"
    path.write_bytes(zeroed_middle(data))
    with pytest.raises(hycloth.ResultsError, match=r"zeroed\.h5 is damaged"):
        contents(path)
    # as a user runs it: one line, exit 1, no traceback
    proc = subprocess.run(PYTHON + ["info", path], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "zeroed.h5 is damaged" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""


def test_changed_data_is_refused_by_its_checksum(written, tmp_path, capsys):
    """Data changed behind HDF5's back, as a zeroed block does it: the last row's energies 0."""
    _, out, _, _ = written
    path = tmp_path / "edited.h5"
    path.write_bytes(out.read_bytes())
    with h5py.File(path, "r+") as f:
        stats = f["stats"][()]
        stats["kinetic_energy"][-1] = stats["potential_energy"][-1] = 0
        f["stats"][...] = stats
        position = f["steps/000003/position"][()]
        position[7, 2] += 1e-9
        f["steps/000003/position"][...] = position
    with hycloth.open(path) as run:
        run.positions(2)  # untouched steps still read
        with pytest.raises(hycloth.ResultsError, match=r"edited\.h5 is damaged: the data of /stats does not match its checksum"):
            run.stats
        with pytest.raises(hycloth.ResultsError, match=r"edited\.h5 is damaged: the data of /steps/000003/position does not match"):
            run.positions(3)
    status, out_text, err = cli(capsys, "info", path)
    assert status == 1 and out_text == "" and "edited.h5 is damaged" in err


def test_the_checksums_are_zlib_crc32_of_the_data(written):
    """What docs/output.md says a reader in another language can check."""
    _, out, ck, _ = written
    for path in (out, ck):
        with h5py.File(path, "r") as f:
            datasets = []
            f.visititems(lambda name, item: datasets.append(item) if isinstance(item, h5py.Dataset) else None)
            assert len(datasets) >= 2
            for dataset in datasets:
                assert dataset.attrs["crc32"] == zlib.crc32(np.ascontiguousarray(dataset[()])), dataset.name
    with h5py.File(out, "r") as f:
        assert f.attrs["checksum"] == b"crc32"


def test_a_resumed_run_keeps_its_checksums(written, tmp_path):
    """A restart drops the steps and /stats rows after the checkpoint and appends: the checksums
    follow (the output ran on to step 5 past a checkpoint at step 3, then resumed to step 9)."""
    ranks = written[0]
    run_hycloth(RUN + ["-hc_steps", 3, "-hc_output", "run.h5", "-hc_checkpoint", "ck.h5"], ranks, tmp_path)
    run_hycloth(RUN + ["-hc_output", "run.h5"], ranks, tmp_path)
    run_hycloth(RUN + ["-hc_steps", 9, "-hc_output", "run.h5", "-hc_restart", "ck.h5"], ranks, tmp_path)
    with hycloth.open(tmp_path / "run.h5") as run:
        assert run.attrs["restarts"] == 1 and list(run.stats["step"]) == list(range(1, 10))
        assert run.checksummed and run.verify() == 7 + 1 + 10 * 5  # the mesh, /stats, steps 0 to 9


def without_checksums(source, path):
    """The file as a hycloth from before checksums wrote it: HDF5's oldest format, no crc32
    attributes, no root attribute checksum."""
    with h5py.File(source, "r") as src, h5py.File(path, "w", libver="earliest") as dst:
        def copy(name, item):
            if isinstance(item, h5py.Group):
                dst.require_group(name)
            else:
                dst.create_dataset(name, data=item[()])
            for key, value in item.attrs.items():
                if key != "crc32":
                    dst[name].attrs[key] = value
        src.visititems(copy)
        for key, value in src.attrs.items():
            if key != "checksum":
                dst.attrs[key] = value


def test_files_from_before_checksums_still_open(written, tmp_path, capsys):
    _, out, _, expected = written
    old = tmp_path / "old.h5"
    without_checksums(out, old)
    found = contents(old)
    assert found.pop("attrs") != expected["attrs"]  # no root attribute checksum
    assert found == {what: value for what, value in expected.items() if what != "attrs"}
    with hycloth.open(old) as run:
        assert not run.checksummed and run.verify() > 0
    status, text, _ = cli(capsys, "info", old)
    assert status == 0 and "checksums: none" in text
    status, text, _ = cli(capsys, "info", out)
    assert status == 0 and "checksums: all" in text and "match their CRC-32" in text


def test_a_dataset_added_by_another_tool_is_read_unchecked(written, tmp_path):
    """h5py adds a dataset without a checksum to a file that has them: it reads (HDF5 checksums
    the object headers, so damage cannot remove a crc32 attribute unnoticed)."""
    _, out, _, _ = written
    path = tmp_path / "annotated.h5"
    path.write_bytes(out.read_bytes())
    with h5py.File(path, "r+") as f:
        del f["steps/000001/rank"]
        f["steps/000001/rank"] = np.full(36, 7, dtype=np.int32)
    with hycloth.open(path) as run:
        assert run.checksummed and (run.step_field("rank", 1) == 7).all()
        run.verify()


def test_info_into_a_closed_pipe(written):
    """`python -m hycloth info f.h5 | head -1`: no BrokenPipeError traceback."""
    _, out, _, _ = written
    proc = subprocess.run(["bash", "-c", f"{sys.executable} -m hycloth info {out} | head -1"], capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith(f"{out}: hycloth 1") and len(proc.stdout.splitlines()) == 1
    assert proc.stderr == "", proc.stderr
    # the reader gone before the first write, so that the write certainly fails
    reader, writer = os.pipe()
    os.close(reader)
    proc = subprocess.run(PYTHON + ["info", out], stdout=writer, stderr=subprocess.PIPE, text=True, timeout=120)
    os.close(writer)
    assert proc.returncode == 141, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def damage_checkpoint(ck, path, how):
    data = bytearray(ck.read_bytes())
    with h5py.File(ck, "r") as f:
        offset, size = f["velocity"].id.get_offset(), f["velocity"].id.get_storage_size()
    if how == "data zeroed":
        data[offset:offset + size] = bytes(size)  # a CRC-32 of zeros is not zero: this is caught
    elif how == "data flipped":
        data[offset + size // 2] ^= 0x08
    else:  # the middle, wherever that is: metadata or data
        data[len(data) // 2 - 512:len(data) // 2 + 512] = bytes(1024)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("how", ["data zeroed", "data flipped", "middle zeroed"])
def test_a_damaged_checkpoint_is_refused(written, tmp_path, how):
    ranks, _, ck, _ = written
    damage_checkpoint(ck, tmp_path / "bad_ck.h5", how)
    proc = run_hycloth(RUN + ["-hc_steps", 8, "-hc_restart", "bad_ck.h5", "-hc_output", "resumed.h5"], ranks, tmp_path, check=False)
    if how == "middle zeroed" and proc.returncode == 0:
        # the middle held nothing the run reads (free space of the file): it must resume exactly
        # as the undamaged checkpoint does
        (tmp_path / "good_ck.h5").write_bytes(ck.read_bytes())
        run_hycloth(RUN + ["-hc_steps", 8, "-hc_restart", "good_ck.h5", "-hc_output", "good.h5"], ranks, tmp_path)
        assert contents(tmp_path / "resumed.h5")["8/position"] == contents(tmp_path / "good.h5")["8/position"]
        return
    assert proc.returncode != 0
    message = " ".join(petsc_error_message(proc.stdout + proc.stderr))
    assert "bad_ck.h5" in message and "damaged" in message, proc.stdout + proc.stderr
    assert not (tmp_path / "resumed.h5").exists()


def test_a_restart_into_damaged_stats_is_refused(written, tmp_path):
    """-hc_restart goes on in the -hc_output file; its /stats are read back and checked first."""
    ranks, out, ck, _ = written
    path = tmp_path / "run.h5"
    path.write_bytes(out.read_bytes())
    (tmp_path / "ck.h5").write_bytes(ck.read_bytes())
    with h5py.File(path, "r+") as f:  # a value changed, its checksum not
        stats = f["stats"][()]
        stats["time"][0] = 1.0
        f["stats"][...] = stats
    proc = run_hycloth(RUN + ["-hc_steps", 8, "-hc_restart", "ck.h5", "-hc_output", "run.h5"], ranks, tmp_path, check=False)
    assert proc.returncode != 0
    message = " ".join(petsc_error_message(proc.stdout + proc.stderr))
    assert "run.h5 is damaged" in message and "'/stats'" in message, proc.stdout + proc.stderr


damages = st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 512), st.sampled_from(["flip", "zero", "random"])),
                   min_size=1, max_size=4)


@FUZZ
@given(damage=damages, cut=st.one_of(st.none(), st.floats(0.05, 1, exclude_max=True)))
def test_fuzzed_damage(written, tmp_path, damage, cut):
    """Any mix of flipped, zeroed and random runs of bytes, and a cut: the same data or a
    ResultsError naming the file."""
    _, out, _, expected = written
    data = bytearray(out.read_bytes())
    rng = random.Random(repr(damage))
    for where, length, kind in damage:
        start = int(where * len(data))
        for i in range(start, min(start + length, len(data))):
            data[i] = {"flip": data[i] ^ 0xFF, "zero": 0, "random": rng.randrange(256)}[kind]
    if cut is not None:
        data = data[:int(cut * len(data))]
    path = tmp_path / "fuzzed.h5"
    path.write_bytes(bytes(data))
    assert_reads_same_or_refused(path, expected)


def test_damage_to_a_file_of_many_steps_never_crashes_the_reader(long_written, tmp_path):
    """Past 8 links or attributes HDF5 by default moves them out of the object header into a fractal
    heap and a v2 B-tree, and HDF5 1.10 reading a damaged one aborted the interpreter (free():
    invalid pointer; seeds 2 and 4 here did). The writer keeps them in the object headers, which
    HDF5 checksums. Each damaged copy is read in a process of its own, so an abort fails the test."""
    data = long_written.read_bytes()
    for seed in range(12):
        path = tmp_path / f"flipped{seed}.h5"
        path.write_bytes(flipped(data, seed))
        proc = subprocess.run([sys.executable, "-c", f"import hycloth, sys; sys.path.insert(0, {str(TESTS)!r});"
                               f"from test_damaged_results import contents\ntry: contents({str(path)!r})\n"
                               f"except hycloth.ResultsError as e: print('refused', e)"],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, f"seed {seed}: the reader died ({proc.returncode}): {proc.stderr[-2000:]}"
