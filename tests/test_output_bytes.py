"""Output files hold no uninitialised bytes: the /stats rows come from a C struct of ints and
doubles with padding, which once went into the file as it was in memory (heap contents, and two
runs' files differed). The rows are zeroed before they are filled and stored packed (no padding in
the file, so their checksum covers values only): read here as stored on disk (the raw chunk,
before any type conversion h5py would do), two runs' rows are equal byte for byte but the wall
times, and any padding the file type has is zero."""
import h5py
import numpy as np
import pytest

from conftest import SMALL, run_hycloth


def raw_rows(path):
    """The /stats rows as bytes on disk, one row per line of a uint8 array, and the dtype's fields."""
    with h5py.File(path, "r") as f:
        stats = f["stats"]
        assert stats.chunks and stats.shape[0] <= stats.chunks[0], "one chunk expected for a short run"
        size = stats.id.get_type().get_size()
        _, raw = stats.id.read_direct_chunk((0,))
        rows = np.frombuffer(raw, np.uint8)[:stats.shape[0] * size].reshape(stats.shape[0], size)
        return rows, stats.dtype


def padding_columns(dtype):
    used = np.zeros(dtype.itemsize, bool)
    for field, offset in dtype.fields.values():
        used[offset:offset + field.itemsize] = True
    return np.flatnonzero(~used)


@pytest.mark.parametrize("ranks", [1, 2])
def test_stats_rows_are_reproducible_bytes(tmp_path, ranks):
    # glibc fills each new block with this byte's complement (MALLOC_PERTURB_), so an unset byte
    # shows up every time rather than by chance (fresh heap pages are zeros)
    args = SMALL + ["-hc_steps", 30, "-hc_output_every", 10]
    for name in ("a.h5", "b.h5"):
        run_hycloth(args + ["-hc_output", name], ranks=ranks, cwd=tmp_path, env={"MALLOC_PERTURB_": "165"})
    a, dtype = raw_rows(tmp_path / "a.h5")
    b, _ = raw_rows(tmp_path / "b.h5")
    assert a.shape == (30, dtype.itemsize)
    pad = padding_columns(dtype)
    assert not a[:, pad].any() and not b[:, pad].any(), "padding bytes of /stats rows are not zero"
    wall = dtype.fields["wall_seconds"][1]
    keep = np.ones(dtype.itemsize, bool)
    keep[wall:wall + 8] = False  # the only field that differs between two runs
    assert np.array_equal(a[:, keep], b[:, keep])
