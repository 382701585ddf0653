"""Bad input, fuzzed with hypothesis: scene files and command lines with any mix of sensible and
absurd values (options without a value, integers past 2^31, words for numbers among them), broken YAML, and Wavefront OBJ meshes built from valid and broken lines. For every case hycloth
must either run (and then write a complete file) or stop with a clear error: a PETSc error message
or a "hycloth:" line naming the problem, a non-zero exit, no signal, no hang, and no file that says
it is complete. The number of cases is bounded (HYCLOTH_FUZZ_EXAMPLES, default 40 per test) and
the cases are derandomized, so the suite stays short and a failure reproduces."""
import math
import os
import subprocess

import h5py
from hycloth import runs
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import petsc_error_message

EXAMPLES = int(os.environ.get("HYCLOTH_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
CASE_TIMEOUT = 60  # seconds: every case is a tiny cloth for a few steps; longer is a hang
# always small and short, whatever the case says, unless it overrides these (then it is bounded by
# the values offered below)
BASE = ["-hc_nx", 5, "-hc_ny", 4, "-hc_steps", 5, "-hc_output_every", 2]

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0, -1, 1e-300, 1e300, 0.2, 1, 3, 25, 1e6, -0.0]),
    st.integers(min_value=-10**12, max_value=10**12),
)
words = st.text(alphabet=st.characters(blacklist_categories=("Cs", "Cc")), max_size=12)


def number_text(x):
    if isinstance(x, float) and math.isnan(x):
        return ".nan"
    if isinstance(x, float) and math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    return repr(x)


def yaml_scalar(value):
    if value is None:
        return ""  # a key without a value
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return ",".join(number_text(v) for v in value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return number_text(value)


# Each option with what a user might plausibly or absurdly write for it
SMALL_INT = st.one_of(st.integers(min_value=-5, max_value=12), st.sampled_from([0, -2**31, 2**31, 10**9]))
VECTOR = st.lists(numbers, min_size=0, max_size=5)
OPTIONS = {
    "hc_integrator": st.one_of(st.sampled_from(["explicit", "rk4", "implicit", "hybrid"]), words),
    "hc_dt": numbers,
    "hc_steps": st.integers(min_value=-3, max_value=20),
    "hc_hybrid_threshold": numbers,
    "hc_output_every": SMALL_INT,
    "hc_nx": SMALL_INT,
    "hc_ny": SMALL_INT,
    "hc_width": numbers,
    "hc_height": numbers,
    "hc_density": numbers,
    "hc_mass": numbers,
    "hc_orientation": st.one_of(st.sampled_from(["vertical", "horizontal"]), words),
    "hc_origin": VECTOR,
    "hc_initial_stretch": numbers,
    "hc_ks": numbers,
    "hc_kc": numbers,
    "hc_kshear": numbers,
    "hc_kbend": numbers,
    "hc_kd": numbers,
    "hc_pins": st.one_of(st.sampled_from(["top_left,top_right", "none", "left", "bottom", "top_left,left"]), words),
    "hc_pin_indices": st.lists(st.integers(min_value=-3, max_value=40), max_size=4).map(lambda l: ",".join(map(str, l))),
    "hc_pin_velocity": VECTOR,
    "hc_effects": st.one_of(st.lists(st.sampled_from(["gravity", "drag", "wind", "plane", "sphere", "box", "none", "wnd"]),
                                     max_size=4).map(",".join), words),
    "hc_gravity": VECTOR,
    "hc_wind_velocity": VECTOR,
    "hc_wind_coefficient": numbers,
    "hc_sphere_radius": numbers,
    "hc_plane_normal": VECTOR,
    "hc_box_min": VECTOR,
    "hc_box_max": VECTOR,
    "hc_regions": SMALL_INT,
    "hc_region1_rect": st.lists(st.integers(min_value=-2, max_value=12), max_size=5).map(lambda l: ",".join(map(str, l))),
    "hc_region1_mass_scale": numbers,
    "hc_ksp_fail": st.one_of(st.sampled_from(["warn", "error"]), words),
    "hc_ksp_fallback": st.one_of(st.sampled_from(["cg", "none"]), words),
    "hc_contact": st.one_of(st.sampled_from(["solve", "project"]), words),
    "hc_contact_depth": numbers,
    "hc_newton_its": SMALL_INT,
    "hc_newton_rtol": numbers,
    "hc_blowup_factor": numbers,
    "hc_partition": st.one_of(st.sampled_from(["metis", "contiguous", "metis_recursive"]), words),
    "hc_checkpoint_every": SMALL_INT,
    "ksp_type": st.sampled_from(["cg", "richardson", "gmres", "nosuchksp"]),
    "ksp_max_it": SMALL_INT,
    "ksp_rtol": numbers,
    "hc_dtt": numbers,  # a misspelling
}
# what PETSc 3.18 reads wrong by itself: no value (a bare list option was its first choice), an
# integer past 2^31 (wrapped), an empty text, a word for a number
HOLES = st.sampled_from([None, "", 2**32 + 5, 2**31, -2**31 - 1, 10**20, "x", "1e-3s"])
scenes = st.dictionaries(st.sampled_from(sorted(OPTIONS)), st.none(), max_size=8).flatmap(
    lambda keys: st.fixed_dictionaries({k: st.one_of(OPTIONS[k], HOLES) for k in keys}))


def run_case(tmp_path, args):
    """Runs hycloth (one rank, no mpiexec: an MPI singleton) and checks the verdict every case
    must meet; returns the runs.Result."""
    out = tmp_path / "fuzz.h5"
    for stale in (out, tmp_path / "fuzz.xmf"):
        stale.unlink(missing_ok=True)
    args = BASE + args + ["-hc_output", out]
    try:
        proc = runs.run(args, ranks=None, cwd=tmp_path, timeout=CASE_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"hang: {' '.join(runs.command(args, None))} ran for more than {CASE_TIMEOUT} s")
    text = proc.text
    where = f"{' '.join(proc.command)}\n--- exit {proc.returncode}\n{text[-4000:]}"
    assert proc.returncode >= 0, f"killed by signal {-proc.returncode}: {where}"
    assert "Caught signal" not in text and "Segmentation" not in text, where
    if proc.returncode == 0:
        if out.exists():
            with h5py.File(out, "r") as f:
                assert f.attrs["complete"] == 1, where
    else:
        message = petsc_error_message(text) + [l for l in text.splitlines() if l.startswith("hycloth: ")]
        assert any(line.strip() for line in message), f"an error without a message: {where}"
        if out.exists():
            with h5py.File(out, "r") as f:
                assert f.attrs["complete"] == 0, where
    return proc


@FUZZ
@given(scene=scenes)
def test_fuzzed_scene_values(tmp_path, scene):
    path = tmp_path / "scene.yaml"
    path.write_text("".join(f"{k}: {yaml_scalar(v)}\n" for k, v in scene.items()))
    run_case(tmp_path, ["-options_file_yaml", path])


def command_line(scene):
    """A scene as command-line options; None is the option alone (followed by the next option)"""
    args = []
    for key, value in scene.items():
        args.append(f"-{key}")
        if value is not None:
            args.append(yaml_scalar(value).strip('"') if isinstance(value, str) else yaml_scalar(value))
    return args


@FUZZ
@given(scene=scenes)
def test_fuzzed_command_line(tmp_path, scene):
    run_case(tmp_path, command_line(scene))


yaml_junk = st.one_of(
    st.text(max_size=200),
    st.lists(st.sampled_from(["hc_dt: 1e-3", "hc_dt: [1, 2", "  - x", "hc_ks:", ": 3", "{", "hc_nx: 4\n  hc_ny: 3",
                              "\t hc_steps: 2", "a: &x 1\nb: *y", "---", "...", "%YAML 9.9", "hc_kd: '0.01"]),
             max_size=6).map("\n".join),
)


@FUZZ
@given(text=yaml_junk)
def test_fuzzed_scene_text(tmp_path, text):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    run_case(tmp_path, ["-options_file_yaml", path])


coordinate = st.one_of(st.floats(min_value=-2, max_value=2), st.sampled_from(["nan", "inf", "1e400", "x", "", "0x1p3"]))
index = st.one_of(st.integers(min_value=-12, max_value=14), st.sampled_from(["0", "1/1/1", "2//3", "a", "99999999999"]))
vertex = st.tuples(coordinate, coordinate, coordinate).map(lambda c: "v " + " ".join(map(str, c)))
face = st.lists(index, min_size=0, max_size=6).map(lambda ix: "f " + " ".join(map(str, ix)))
# mostly vertices and faces, so that cases get past the first line; raw junk is the bytes test's
obj_line = st.one_of(
    vertex, vertex, face, face, face,
    st.tuples(coordinate, coordinate).map(lambda c: "v " + " ".join(map(str, c))),
    st.sampled_from(["g hem", "g", "o thing", "vt 0 1", "vn 0 0 1", "s off", "usemtl x", "# comment",
                     "l 1 2", "p 1", "mtllib a.mtl", "\\", "v 0 0 0 \\", "f 1 2 3 \\", "", "f 1 2 3 4 5"]),
)
# a square of four quads as a base, so that many cases get past the parser into the solver
BASE_MESH = ["v 0 0 0", "v 0.5 0 0", "v 1 0 0", "v 0 0 -0.5", "v 0.5 0 -0.5", "v 1 0 -0.5",
             "v 0 0 -1", "v 0.5 0 -1", "v 1 0 -1", "f 1 2 5 4", "f 2 3 6 5", "f 4 5 8 7", "f 5 6 9 8"]
obj_files = st.tuples(st.booleans(), st.lists(obj_line, max_size=12)).map(
    lambda t: "\n".join(BASE_MESH + t[1] if t[0] else t[1]))


@FUZZ
@given(text=obj_files, pins=st.sampled_from([[], ["-hc_pin_indices", "0,2"], ["-hc_pin_indices", "0,50"]]))
def test_fuzzed_mesh_files(tmp_path, text, pins):
    path = tmp_path / "mesh.obj"
    path.write_text(text)
    run_case(tmp_path, ["-hc_mesh", path] + pins)


@FUZZ
@given(data=st.binary(max_size=400))
def test_fuzzed_mesh_bytes(tmp_path, data):
    path = tmp_path / "mesh.obj"
    path.write_bytes(data)
    run_case(tmp_path, ["-hc_mesh", path])


def verdict(tmp_path, args, ranks):
    """(exit status, the error's first message line) of a run, or (0, /mesh's arrays)"""
    out = tmp_path / f"chunks{ranks}.h5"
    out.unlink(missing_ok=True)
    proc = runs.run(BASE + args + ["-hc_output", out], ranks=ranks, cwd=tmp_path, timeout=CASE_TIMEOUT)
    if proc.returncode:
        lines = [line.strip() for line in petsc_error_message(proc.text) if line.strip()]
        return proc.returncode != 0, lines[:1]
    with h5py.File(out, "r") as f:
        return False, {name: f["mesh"][name][()].tolist() for name in f["mesh"]}


@FUZZ
@given(text=obj_files)
def test_fuzzed_mesh_files_read_alike_in_chunks(tmp_path, text):
    """every rank reads its own chunk of the file (src/model/obj_read.c): at 3 ranks a fuzzed file
    is refused with the message 1 rank gives, or read into the same /mesh"""
    path = tmp_path / "mesh.obj"
    path.write_text(text)
    one, three = verdict(tmp_path, ["-hc_mesh", path], 1), verdict(tmp_path, ["-hc_mesh", path], 3)
    assert one == three, f"1 rank: {one}\n3 ranks: {three}\nfile:\n{text}"
