"""python -m hycloth render / plot / info on a real 2-rank run: PNGs of the asked size that show a
cloth (coverage, colours), a GIF with one frame per output step, the colourings that need fields
the writer does not store yet, colliders, and help and errors that name the file or argument."""
import shutil
import subprocess

import h5py
import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from PIL import Image

from conftest import REPO, TIMEOUT, run_hycloth
from hycloth.__main__ import main

PYTHON = REPO / "build" / "venv" / "bin" / "python"
NX = NY = 10
STEPS, EVERY = 60, 10
SIZE = (640, 480)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pictures")
    out = tmp / "run.h5"
    run_hycloth(["-hc_nx", NX, "-hc_ny", NY, "-hc_steps", STEPS, "-hc_output_every", EVERY, "-hc_output", out],
                ranks=2, cwd=tmp)
    return out


@pytest.fixture(scope="module")
def annotated_file(run_file, tmp_path_factory):
    """The run with chosen per-particle rank and implicit flags (half the cloth each, so the
    colours are predictable) and a sphere collider, which the writer does not make yet."""
    out = tmp_path_factory.mktemp("annotated") / "annotated.h5"
    shutil.copy(run_file, out)
    n = NX * NY
    with h5py.File(out, "a") as f:
        for group in f["steps"].values():
            del group["rank"], group["implicit"]
            group["rank"] = (np.arange(n) >= n // 2).astype(np.int32)
            group["implicit"] = (np.arange(n) % NX < NX // 2).astype(np.int32)
        ball = f.create_group("colliders/ball")
        ball.attrs["type"] = "sphere"
        ball.attrs["center"] = [0.5, -0.3, -0.6]  # in front of the cloth, as the view looks
        ball.attrs["radius"] = 0.2
    return out


def cli(capsys, *args):
    """main() in this process: (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def pixels(path):
    image = Image.open(path)
    return image.size, np.asarray(image.convert("RGB")).reshape(-1, 3).astype(int)


def hue_share(rgb, lo, hi, saturation=0.35):
    """Share of the picture's pixels that are coloured (saturated) with a hue in [lo, hi) degrees."""
    hsv = rgb_to_hsv(rgb / 255.0)
    hue = hsv[:, 0] * 360
    return ((hsv[:, 1] >= saturation) & (hsv[:, 2] > 0.2) & (hue >= lo) & (hue < hi)).mean()


def covered(rgb):
    """Share of pixels that are not the white background."""
    return (rgb.min(axis=1) < 235).mean()


def test_render_strain_png(run_file, tmp_path, capsys):
    png = tmp_path / "frame.png"
    code, out, err = cli(capsys, "render", run_file, "-o", png, "--size", "640x480")
    assert code == 0, err
    assert f"Wrote {png} (step {STEPS})" in out
    size, rgb = pixels(png)
    assert size == SIZE and png.stat().st_size > 20_000
    assert covered(rgb) > 0.10  # a cloth, not a blank figure
    assert len(np.unique(rgb, axis=0)) > 300  # lit faces and a colour scale, not flat fills
    assert hue_share(rgb, 345, 360) + hue_share(rgb, 0, 15) > 0.002  # stretched (red) faces near the pins


def test_render_plain_and_initial_step(run_file, tmp_path, capsys):
    plain, first = tmp_path / "plain.png", tmp_path / "first.png"
    assert cli(capsys, "render", run_file, "-o", plain, "--color", "plain", "--size", "640x480")[0] == 0
    assert cli(capsys, "render", run_file, "-o", first, "--step", 0, "--size", "640x480")[0] == 0
    _, rgb = pixels(plain)
    assert covered(rgb) > 0.10
    assert hue_share(rgb, 195, 225) > 0.05  # the plain blue cloth
    assert hue_share(rgb, 345, 360) + hue_share(rgb, 0, 30) < 1e-4  # and nothing red
    # at step 0 the cloth is at rest: no strain, so no red or blue faces (left of the colour bar)
    (width, height), rgb0 = pixels(first)
    cloth = rgb0.reshape(height, width, 3)[:, : int(0.7 * width)].reshape(-1, 3)
    assert covered(cloth) > 0.10
    assert hue_share(cloth, 345, 360, 0.2) + hue_share(cloth, 0, 15, 0.2) + hue_share(cloth, 200, 240, 0.2) < 1e-4


def test_rank_and_implicit_colourings_of_a_real_run(run_file, tmp_path, capsys):
    for coloring in ("rank", "implicit"):
        png = tmp_path / f"{coloring}.png"
        assert cli(capsys, "render", run_file, "-o", png, "--color", coloring, "--size", "640x480")[0] == 0
        assert covered(pixels(png)[1]) > 0.10


def test_colourings_that_need_fields_a_file_lacks(run_file, tmp_path, capsys):
    old = tmp_path / "run.h5"
    shutil.copy(run_file, old)
    with h5py.File(old, "a") as f:
        for group in f["steps"].values():
            del group["rank"], group["implicit"]
    for coloring in ("rank", "implicit"):
        code, _, err = cli(capsys, "render", old, "-o", tmp_path / "x.png", "--color", coloring)
        assert code == 1
        assert f"--color {coloring}:" in err and f"'{coloring}'" in err and "/steps/NNNNNN" in err
        assert "run.h5" in err and "lacks" in err
    assert not (tmp_path / "x.png").exists()


def test_rank_and_implicit_colourings_with_the_fields(annotated_file, tmp_path, capsys):
    by_rank, by_implicit = tmp_path / "rank.png", tmp_path / "implicit.png"
    assert cli(capsys, "render", annotated_file, "-o", by_rank, "--color", "rank", "--size", "640x480")[0] == 0
    assert cli(capsys, "render", annotated_file, "-o", by_implicit, "--color", "implicit", "--size", "640x480")[0] == 0
    _, rgb = pixels(by_rank)
    assert hue_share(rgb, 195, 215) > 0.02 and hue_share(rgb, 20, 35) > 0.02  # tab10 blue and orange halves
    _, rgb = pixels(by_implicit)
    assert hue_share(rgb, 5, 20) > 0.02  # the implicit half


def test_layers_colouring_shows_both_halves(run_file, tmp_path, capsys):
    png = tmp_path / "layers.png"
    assert cli(capsys, "render", run_file, "-o", png, "--color", "layers", "--size", "640x480")[0] == 0
    _, rgb = pixels(png)
    assert covered(rgb) > 0.10
    assert hue_share(rgb, 195, 215) > 0.02 and hue_share(rgb, 35, 50) > 0.02  # the blue half and the amber half
    assert hue_share(rgb, 345, 360) + hue_share(rgb, 0, 20) < 1e-4  # and no strain or implicit reds


def test_layers_cut_across_the_axis_the_layers_touch():
    """A 2:1 grid folded across its shorter side: cut there, not across the longest axis, which
    is the cut of a cloth whose layers do not touch."""
    from types import SimpleNamespace
    from hycloth.render import FaceLayers

    nx, ny, h = 9, 5, 0.125  # 1 m by 0.5 m
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    index = (j * nx + i).reshape(ny, nx)
    rest = np.stack([h * i.ravel(), h * j.ravel(), np.zeros(nx * ny)], axis=1)
    springs = np.concatenate([np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], 1),
                              np.stack([index[:-1].ravel(), index[1:].ravel()], 1)])
    faces = np.stack([index[:-1, :-1].ravel(), index[:-1, 1:].ravel(), index[1:, 1:].ravel(), index[1:, :-1].ravel()], 1)
    mesh = SimpleNamespace(rest_position=rest, springs=springs, spring_family=np.zeros(len(springs), int), faces=faces)
    middle = 0.25
    folded = rest.copy()  # the rows past y = 0.25 laid back over the others, 1 mm above them
    past = rest[:, 1] > middle + 1e-12
    folded[past, 1] = 2 * middle - rest[past, 1]
    folded[past, 2] = 1e-3
    layers = FaceLayers(mesh, [folded])
    assert layers.axis == 1 and layers.labels() == ("rest y < 0.25 m", "rest y > 0.25 m")
    assert np.bincount(layers.part).tolist() == [2 * (nx - 1), 2 * (nx - 1)]
    flat = FaceLayers(mesh, [rest])
    assert flat.axis == 0 and np.bincount(flat.part).tolist() == [4 * 4, 4 * 4]


def test_colliders_are_drawn(run_file, annotated_file, tmp_path, capsys):
    without, with_ball = tmp_path / "without.png", tmp_path / "with.png"
    assert cli(capsys, "render", run_file, "-o", without, "--color", "plain", "--size", "640x480")[0] == 0
    assert cli(capsys, "render", annotated_file, "-o", with_ball, "--color", "plain", "--size", "640x480")[0] == 0
    def dim(rgb):  # the sphere's shaded grey over the cloth: darker than cloth and background, lighter than text
        value = rgb_to_hsv(rgb / 255.0)[:, 2]
        return ((value > 0.2) & (value < 0.45)).mean()
    assert dim(pixels(with_ball)[1]) > dim(pixels(without)[1]) + 0.01  # about 2% of the picture


def test_gif_movie_has_a_frame_per_output_step(run_file, tmp_path, capsys):
    gif = tmp_path / "run.gif"
    code, out, err = cli(capsys, "render", run_file, "--movie", gif, "--every", 2, "--size", "320x240")
    assert code == 0, err
    frames = list(range(0, STEPS + 1, EVERY))[::2]  # every 2nd output step, the last included
    assert f"({len(frames)} frames)" in out
    with Image.open(gif) as image:
        assert image.n_frames == len(frames) and image.size == (320, 240)
        image.seek(image.n_frames - 1)
        assert covered(np.asarray(image.convert("RGB")).reshape(-1, 3).astype(int)) > 0.05


def test_mp4_movie_needs_ffmpeg(run_file, tmp_path, capsys):
    mp4 = tmp_path / "run.mp4"
    code, out, err = cli(capsys, "render", run_file, "--movie", mp4, "--size", "320x240")
    if shutil.which("ffmpeg"):
        assert code == 0 and mp4.stat().st_size > 1000
    else:
        assert code == 1 and "needs ffmpeg on PATH" in err and "--movie out.gif" in err and not mp4.exists()


def test_plot_stats_png(run_file, tmp_path, capsys):
    png = tmp_path / "stats.png"
    code, out, err = cli(capsys, "plot", run_file, "-o", png, "--size", "800x600")
    assert code == 0, err
    assert f"Wrote {png} ({STEPS} steps)" in out
    size, rgb = pixels(png)
    assert size == (800, 600)
    # each curve in its colour: energies (red, blue), implicit share (orange), iterations (green)
    for lo, hi in ((355, 360), (200, 210), (25, 32), (115, 125)):
        assert hue_share(rgb, lo, hi, 0.6) > 2e-4, f"no curve of hue {lo}-{hi}"
    assert covered(rgb) > 0.05


def test_info(run_file, capsys):
    code, out, _ = cli(capsys, "info", run_file)
    assert code == 0
    assert f"{NX * NY} particles" in out and "on 2 rank(s)" in out and f"0 to {STEPS}" in out


@pytest.mark.parametrize("args, message", [
    (["render", "{tmp}/nothere.h5", "-o", "{tmp}/f.png"], "nothere.h5: no such file"),
    (["render", "{text}", "-o", "{tmp}/f.png"], "notes.h5 is not an HDF5 file"),
    (["render", "{run}", "-o", "{tmp}/nodir/f.png"], "-o {tmp}/nodir/f.png: directory {tmp}/nodir does not exist"),
    (["render", "{run}", "-o", "{tmp}/f.jpg"], "-o {tmp}/f.jpg: the frame is written as PNG"),
    (["render", "{run}", "-o", "{tmp}/f.png", "--step", "7"], "--step 7: "),
    (["render", "{run}"], "say where to draw: -o frame.png, --movie"),
    (["render", "{run}", "--movie", "{tmp}/m.avi2"], "m.avi2: a movie is .gif"),
    (["plot", "{run}", "-o", "{tmp}/nodir/s.png"], "-o {tmp}/nodir/s.png: directory"),
])
def test_errors_name_the_file_or_argument(run_file, tmp_path, capsys, args, message):
    text = tmp_path / "notes.h5"
    text.write_text("hello\n")
    fill = dict(tmp=tmp_path, run=run_file, text=text)
    code, _, err = cli(capsys, *[a.format(**fill) for a in args])
    assert code == 1
    assert message.format(**fill) in err and err.startswith(f"python -m hycloth {args[0]}: error: ")


def test_bad_arguments_are_named_by_argparse(run_file, capsys):
    for args, named in ((["render", run_file, "-o", "x.png", "--size", "big"], "--size"),
                        (["render", run_file, "-o", "x.png", "--color", "pink"], "--color"),
                        (["render", run_file, "--movie", "x.gif", "--every", "0"], "--every"),
                        (["plot", run_file], "-o/--output")):
        with pytest.raises(SystemExit) as exit_:
            main([str(a) for a in args])
        assert exit_.value.code == 2
        assert named in capsys.readouterr().err


def test_help_from_the_command_line():
    def run(*args):
        proc = subprocess.run([str(PYTHON), "-m", "hycloth", *args], capture_output=True, text=True, timeout=TIMEOUT)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout
    top = run("--help")
    assert all(word in top for word in ("render", "plot", "info"))
    render = run("render", "--help")
    assert all(word in render for word in ("--step", "--movie", "--color", "strain", "implicit", "rank", "layers", "plain", "--every"))
    assert "-o" in run("plot", "--help") and "RUN.h5" in run("info", "--help")
    proc = subprocess.run([str(PYTHON), "-m", "hycloth"], capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 2 and "COMMAND" in proc.stderr
