"""hycloth.Cloth at 1 and 2 ranks: stepped from Python it gives the executable's results, its
KSP takes a Python PC and a monitor, its options come and go with it, and it leaks nothing.

Every Cloth runs in tests/python_driver.py under mpiexec (this process never starts MPI); the
driver runs at each rank count once, under -malloc_debug -malloc_dump, and the tests here check
what it recorded."""
import json
import os
import pickle
import re
import subprocess
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest
from hycloth import runs

from conftest import REPO, TIMEOUT, run_hycloth

PYTHON = runs.PYTHON
DRIVER = Path(__file__).resolve().parent / "python_driver.py"

# 20 steps of an 8x8 cloth; solves to 1e-10 so that rank counts agree closely
SCENE = {"hc_nx": 8, "hc_ny": 8, "hc_steps": 20, "hc_output_every": 5, "ksp_rtol": 1e-10}
# a step of 2 ms: the implicit set changes often, so the matrix is rebuilt several times
REBUILDING = {"hc_nx": 8, "hc_ny": 8, "hc_dt": 2e-3, "hc_output": "none"}
PC_STEPS = 40
# PETSc's dump of memory still allocated at PetscFinalize: "[ 0] 832 bytes PetscSFLinkCreate() at ..."
MALLOC_DUMP = re.compile(r"^\[\s*\d+\]\s*\d+ bytes \S+\(\)", re.MULTILINE)


def command_line(options):
    return [a for k, v in options.items() for a in (f"-{k}", str(v))]


def run_driver(tmp_path, ranks, scenarios, petsc_args=(), check=True):
    """Runs the driver's scenarios on `ranks` ranks; returns (rank 0's results, the process)."""
    spec, out = tmp_path / "spec.json", tmp_path / "results.pickle"
    spec.write_text(json.dumps({"scenarios": scenarios}))
    proc = runs.run([DRIVER, spec, out, *petsc_args], ranks, cwd=tmp_path, exe=[PYTHON])
    if check:
        assert proc.returncode == 0, f"driver exited {proc.returncode}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    return (pickle.loads(out.read_bytes()) if out.exists() else None), proc


class Session:
    """One rank count: the executable's file and everything the driver recorded."""

    def __init__(self, ranks, tmp_path):
        self.ranks, self.dir = ranks, tmp_path
        self.exe_h5 = tmp_path / "exe.h5"
        run_hycloth(command_line(SCENE) + ["-hc_output", self.exe_h5], ranks=ranks, cwd=tmp_path)
        self.py_h5 = tmp_path / "py.h5"
        scene = tmp_path / "scene.yaml"
        scene.write_text((REPO / "meshes" / "hanging.yaml").read_text())
        scenarios = [
            ["stepped", {"options": {**SCENE, "hc_output": "none"}, "steps": SCENE["hc_steps"], "every": SCENE["hc_output_every"]}],
            ["run", {"options": {**SCENE, "hc_output": str(self.py_h5)}}],
            ["explicit", {"options": {"hc_nx": 4, "hc_ny": 4, "hc_integrator": "rk4", "hc_output": "none"}}],
            ["python_pc", {"options": REBUILDING, "steps": PC_STEPS}],
            ["stepped", {"key": "pc_reference", "options": REBUILDING, "steps": PC_STEPS, "every": PC_STEPS}],
            ["monitor", {"options": REBUILDING, "steps": 20}],
            ["callback_error", {"options": REBUILDING}],
            ["option_error", {"options": {"hc_nx": 1, "hc_output": "none"}}],
            ["options_scope", {"options": {"hc_nx": 5, "hc_ny": 9, "ksp_type": "cg", "hc_output": "none"}, "scene": str(scene)}],
            ["leak_loop", {"options": {**REBUILDING, "hc_nx": 6, "hc_ny": 6}, "loops": 4, "steps": 12}],
        ]
        self.results, self.proc = run_driver(tmp_path, ranks, scenarios, ["-malloc_debug", "-malloc_dump"])


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return {ranks: Session(ranks, tmp_path_factory.mktemp(f"cloth_{ranks}rank")) for ranks in (1, 2)}


@pytest.fixture(params=[1, 2], ids=["1rank", "2ranks"])
def session(request, sessions):
    return sessions[request.param]


def frames(path):
    """{step: (position, velocity)} and the stats table of an output file."""
    with h5py.File(path, "r") as f:
        out = {int(k): (g["position"][()], g["velocity"][()]) for k, g in f["steps"].items()}
        return out, f["stats"][()], dict(f.attrs)


def test_driver_ran_at_the_rank_count(session):
    assert session.results["ranks"] == session.ranks


def test_stepped_from_python_equals_the_executable(session):
    stepped = session.results["stepped"]
    exe, exe_stats, _ = frames(session.exe_h5)
    assert sorted(stepped["positions"]) == sorted(exe) == [0, 5, 10, 15, 20]
    worst = 0.0
    for k, (x, v) in exe.items():
        worst = max(worst, np.abs(stepped["positions"][k] - x).max(), np.abs(stepped["velocities"][k] - v).max())
    assert worst <= 1e-13, f"largest difference from the executable: {worst:.3e}"
    py_stats = stepped["stats"]
    assert [s["step"] for s in py_stats] == list(exe_stats["step"])
    for field in ("implicit_particles", "subregions", "ksp_iterations", "ksp_reason"):
        assert [s[field] for s in py_stats] == list(exe_stats[field]), field
    for field in ("time", "kinetic_energy", "potential_energy", "ksp_residual"):
        np.testing.assert_allclose([s[field] for s in py_stats], exe_stats[field], rtol=1e-12, atol=1e-300, err_msg=field)
    assert sum(s["implicit_particles"] > 0 for s in py_stats) > 0  # the solve was exercised
    assert stepped["step_number"] == 20 and stepped["time"] == pytest.approx(0.02)
    assert stepped["particles"] == 64 and stepped["integrator"] == "hybrid"
    assert stepped["spring_counts"] == {"structural": 112, "shear": 98, "bending": 96}


def test_run_from_python_writes_the_executables_file(session):
    assert session.results["run"]["step_number"] == SCENE["hc_steps"]
    exe, exe_stats, exe_attrs = frames(session.exe_h5)
    py, py_stats, py_attrs = frames(session.py_h5)
    assert sorted(py) == sorted(exe)
    for k in exe:
        np.testing.assert_allclose(py[k][0], exe[k][0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(py[k][1], exe[k][1], rtol=0, atol=1e-13)
    assert py_stats.dtype == exe_stats.dtype and len(py_stats) == len(exe_stats)
    for field in exe_stats.dtype.names:
        if field != "wall_seconds":
            np.testing.assert_allclose(py_stats[field], exe_stats[field], rtol=1e-12, err_msg=field)
    for name in ("complete", "particles", "integrator", "dt", "steps", "output_every", "ranks", "format"):
        assert py_attrs[name] == exe_attrs[name], name
    options = py_attrs["options"].decode() if isinstance(py_attrs["options"], bytes) else py_attrs["options"]
    assert "-hc_nx 8" in options and "-hc_output_every 5" in options


def test_explicit_integrators_have_no_ksp(session):
    explicit = session.results["explicit"]
    assert explicit["integrator"] == "rk4" and explicit["ksp"] is None and explicit["matrix"] is None
    assert explicit["moved"] > 0


def test_positions_in_input_order_agree_at_any_rank_count(sessions):
    one, two = sessions[1].results["stepped"], sessions[2].results["stepped"]
    worst = max(np.abs(one["positions"][k] - two["positions"][k]).max() for k in one["positions"])
    # solves to 1e-10; SOR is block Jacobi across ranks, so not to round-off
    assert worst < 1e-9, f"1 and 2 ranks differ by {worst:.3e}"
    # the initial state does not depend on the partition at all
    np.testing.assert_array_equal(one["positions"][0], two["positions"][0])
    # a bigger implicit region, one subregion across the two ranks, default tolerance 1e-6
    one, two = sessions[1].results["pc_reference"], sessions[2].results["pc_reference"]
    assert max(s["crossing_subregions"] for s in two["stats"]) > 0
    worst = np.abs(one["positions"][PC_STEPS] - two["positions"][PC_STEPS]).max()
    assert worst < 1e-8, f"1 and 2 ranks differ by {worst:.3e} after {PC_STEPS} steps"


def test_local_rows_assemble_into_the_gathered_array(session):
    stepped = session.results["stepped"]
    ranges = stepped["ranges"]
    assert len(ranges) == session.ranks
    assert ranges[0][0] == 0 and ranges[-1][1] == 64
    assert all(a[1] == b[0] for a, b in zip(ranges, ranges[1:]))  # contiguous, in rank order
    np.testing.assert_array_equal(stepped["assembled"], stepped["positions"][20])


def test_positions_vec_is_the_live_state(session):
    stepped = session.results["stepped"]
    # the Vec taken before the first step is the same object after 20 steps, and holds their result
    assert stepped["view_same_object"]
    assert stepped["view_norm"] == pytest.approx(np.linalg.norm(stepped["positions"][20]), rel=1e-14)
    assert stepped["view_norm"] != pytest.approx(np.linalg.norm(stepped["positions"][0]), rel=1e-6)
    assert stepped["velocity_view_norm"] == pytest.approx(np.linalg.norm(stepped["velocities"][20]), rel=1e-14)
    assert stepped["view_global_size"] == 3 * 64
    assert sum(stepped["view_local_sizes"]) == 3 * 64 and len(stepped["view_local_sizes"]) == session.ranks
    assert stepped["ksp_is_same_object"]
    assert stepped["after_destroy_view"] == (True, stepped["view_norm"])  # kept, still valid (test_python_lifetime.py)


def test_python_pc_is_used_through_matrix_rebuilds_and_converges(session):
    pc = session.results["python_pc"]
    assert pc["distinct_matrices"] >= 3, "the scene should rebuild the matrix several times"
    # the PC was set up on every matrix the run built, and applied
    assert pc["operators_seen_by_pc"] == pc["distinct_matrices"]
    assert pc["setups"] >= pc["distinct_matrices"] and pc["applies"] > 0
    assert pc["pc_type_at_end"] == "python" and pc["ksp_same_at_end"]
    solved = [k for k, n in enumerate(pc["implicit"]) if n > 0]
    assert len(solved) > PC_STEPS // 2
    assert all(pc["reasons"][k] > 0 for k in solved), pc["reasons"]
    assert max(pc["residuals"][k] for k in solved) < 1e-5
    assert sum(pc["iterations"]) > 0
    # and it solves the same systems: the result matches the default SOR run to the tolerance
    reference = session.results["pc_reference"]["positions"][PC_STEPS]
    assert np.abs(pc["positions"] - reference).max() < 1e-6


def test_ksp_monitor_set_from_python_sees_every_iteration(session):
    mon = session.results["monitor"]
    by_step = {}
    for step, it, rnorm in mon["calls"]:
        by_step.setdefault(step, []).append((it, rnorm))
    assert sum(mon["iterations"]) > 0 and by_step
    for step, iterations in enumerate(mon["iterations"], start=1):
        seen = by_step.get(step, [])
        if not seen:
            continue  # nothing implicit this step: no solve to watch
        assert [it for it, _ in seen] == list(range(iterations + 1)), f"step {step}"
        if iterations:
            assert seen[-1][1] < seen[0][1]  # the residual fell
    assert mon["last_reason"] > 0


def test_exception_in_a_python_monitor_reaches_the_caller(session):
    err = session.results["callback_error"]
    assert err["raised"] == "ZeroDivisionError" and err["message"] == "raised in the monitor"


def test_bad_option_raises_the_librarys_message(session):
    err = session.results["option_error"]
    assert err["type"] == "Error" and err["is_petsc_error"]
    assert "-hc_nx must be at least 2, not 1" in err["message"]
    assert err["options_restored"]


def test_options_live_and_die_with_the_cloth(session):
    scope = session.results["options_scope"]
    assert scope["particles"] == 5 * 9
    assert scope["during"]["hc_nx"] == "5" and scope["during"]["hc_ny"] == "9" and scope["during"]["ksp_type"] == "cg"
    assert scope["before"]["hc_ny"] == "7" and "hc_nx" not in scope["before"]
    assert scope["after"] == scope["before"]  # the user's own value is back, the cloth's are gone
    # a scene file in the dict, overridden by the key after it
    assert scope["scene_particles"] == 5 * 32
    assert scope["scene_during"]["hc_kbend"] == "0.5" and scope["scene_during"]["hc_nx"] == "5"
    assert scope["scene_during"]["hc_ny"] == "32"
    assert scope["scene_after"] == scope["before"]


def test_nothing_leaks(session):
    assert session.results["leak_loop"]["loops"] == 4
    output = session.proc.stdout + session.proc.stderr
    dump = MALLOC_DUMP.findall(output)
    assert not dump, f"-malloc_dump found {len(dump)} blocks still allocated:\n" + "\n".join(dump[:20])


def test_malloc_dump_catches_a_cloth_left_alive(tmp_path):
    # the check above would pass vacuously if -malloc_dump were off: a cloth not destroyed shows
    _, proc = run_driver(tmp_path, 1, [["leak_on_purpose", {"options": {"hc_nx": 4, "hc_ny": 4, "hc_output": "none"}}]],
                         ["-malloc_debug", "-malloc_dump"])
    assert len(MALLOC_DUMP.findall(proc.stdout + proc.stderr)) > 10


def test_import_from_any_directory_without_mpi(tmp_path):
    code = ("import sys, hycloth; r = hycloth.open; print(hycloth.__file__); "
            "print('petsc4py' in sys.modules or 'mpi4py' in sys.modules); "
            "from hycloth import cloth; print(cloth._bindings.__file__)")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([str(PYTHON), "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    package, mpi_loaded, bindings = proc.stdout.split()
    assert Path(package) == REPO / "python" / "hycloth" / "__init__.py"
    assert mpi_loaded == "False"  # reading results needs no MPI
    assert Path(bindings).parent == REPO / "build" / "python" / "hycloth"


def docs_example():
    text = (REPO / "docs" / "python.md").read_text()
    match = re.search(r"<!-- example -->\s*```python\n(.*?)```", text, re.DOTALL)
    assert match, "docs/python.md has no ```python block after <!-- example -->"
    return match.group(1)


def test_the_example_of_the_docs_runs(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "hanging.yaml").write_text((REPO / "meshes" / "hanging.yaml").read_text())
    (tmp_path / "meshes" / "gmsh_drape.msh").write_text((REPO / "meshes" / "gmsh_drape.msh").read_text())
    (tmp_path / "example.py").write_text(docs_example())
    proc = subprocess.run([str(PYTHON), "example.py"], cwd=tmp_path, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    png = tmp_path / "hanging.png"
    assert png.exists() and png.stat().st_size > 10_000
    assert "hycloth 1" in proc.stdout  # the summary of the file it wrote
    assert re.search(r"cg monitor called [1-9]\d* times", proc.stdout), proc.stdout  # switched from Python
    with h5py.File(tmp_path / "hanging.h5", "r") as f:
        assert f.attrs["complete"] == 1
        # run() after one step: the file starts there and ends at the 200 steps of the example
        assert sorted(f["steps"])[0] == "000001" and sorted(f["steps"])[-1] == "000200"
        assert f["stats"]["ksp_iterations"].max() > 0
        last = f["steps"]["000200"]["position"][()]
    # every 5th of the frames (one each 20 steps, from step 1) exported, one OBJ each, read back by meshio to the bit
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == [f"hanging_{k:06d}.obj" for k in (1, 100, 200)]
    assert "3 OBJ frames, the last with 1024 vertices" in proc.stdout, proc.stdout
    assert np.array_equal(meshio.read(tmp_path / "frames" / "hanging_000200.obj").points, last)
    assert re.search(r"drape: 1044 particles, .*t = 0\.0\d\d s", proc.stdout), proc.stdout
