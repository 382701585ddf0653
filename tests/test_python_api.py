"""hycloth's Python API covers the C API (src/hycloth.h), and what issue 17 added to both: the
options prefix (two Cloths alive at once, each as if alone), a mesh given by set_particles,
set_springs and set_pinned, and a force callback (add_force).

The API check imports hycloth.cloth in a subprocess (an MPI singleton: this process never starts
MPI); the rest runs tests/api_driver.py under mpiexec at 1 and 2 ranks."""
import ast
import json
import pickle
import re
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
from hycloth import runs

from conftest import REPO, TIMEOUT, h5_str

PYTHON = runs.PYTHON
DRIVER = Path(__file__).resolve().parent / "api_driver.py"
HEADER = REPO / "src" / "hycloth.h"

# two different cloths: sizes, integrators, KSPs, steps
CLOTH_A = {"hc_nx": 8, "hc_ny": 8, "hc_integrator": "hybrid", "hc_dt": 2e-3, "ksp_type": "cg", "pc_type": "jacobi", "ksp_rtol": 1e-10,
           "hc_output": "none"}
CLOTH_B = {"hc_nx": 6, "hc_ny": 10, "hc_integrator": "implicit", "hc_dt": 1e-3, "ksp_type": "gmres", "pc_type": "bjacobi",
           "hc_kd": 0.01, "hc_output": "none"}
STEPS = 12
GRAVITY, EXTRA = (0.0, 0.0, -9.81), (1.5, -0.5, -4.0)
FORCE_STEPS = 100  # of 2 ms: 0.2 s, in which the cloth swings 4 cm


def header_functions():
    """The PETSC_EXTERN functions of the public header"""
    text = re.sub(r"/\*.*?\*/", " ", HEADER.read_text(), flags=re.S)
    return re.findall(r"PETSC_EXTERN\s+[\w\s\*]+?\b(Cloth\w+)\s*\(", text)


def package_api():
    """C_API and C_API_NOT_WRAPPED as the package has them, each C_API entry resolved with getattr
    (in a subprocess: importing hycloth.cloth starts PETSc)"""
    code = r"""
import inspect, json, sys
import hycloth.cloth as m
out = {"mapped": {}, "unwrapped": m.C_API_NOT_WRAPPED}
for c, target in m.C_API.items():
    owner, _, name = target.rpartition(".")
    obj = getattr(m.Cloth if owner == "Cloth" else m, name, None)
    if isinstance(obj, property):
        kind, func = "property", obj.fget
    else:
        kind, func = ("callable" if callable(obj) else "missing"), obj
    doc = (m.Cloth.__doc__ if name == "__init__" else getattr(func, "__doc__", None)) or ""
    hints = getattr(func, "__annotations__", {}) if func is not None else {}
    out["mapped"][c] = {"target": target, "kind": kind, "doc": doc.strip(), "hints": sorted(hints)}
json.dump(out, sys.stdout)
"""
    proc = subprocess.run([str(PYTHON), "-c", code], capture_output=True, text=True, timeout=TIMEOUT, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def api():
    return package_api()


def test_every_c_function_has_a_python_counterpart_or_a_reason(api):
    functions = header_functions()
    assert len(functions) > 30, f"the header's functions were not found: {functions}"
    mapped, unwrapped = api["mapped"], api["unwrapped"]
    missing = [f for f in functions if f not in mapped and f not in unwrapped]
    assert not missing, f"C functions of src/hycloth.h with no entry in hycloth.cloth.C_API (or a reason in C_API_NOT_WRAPPED): {missing}"
    both = sorted(set(mapped) & set(unwrapped))
    assert not both, f"both wrapped and not: {both}"
    stale = sorted((set(mapped) | set(unwrapped)) - set(functions))
    assert not stale, f"entries for functions the header does not have: {stale}"
    for name, reason in unwrapped.items():
        assert len(reason) > 30, f"{name}: say why it has no counterpart"


def test_each_counterpart_resolves_and_is_documented(api):
    bad = {c: e for c, e in api["mapped"].items() if e["kind"] == "missing"}
    assert not bad, f"counterparts that do not resolve: {bad}"
    undocumented = [e["target"] for e in api["mapped"].values() if len(e["doc"]) < 20]
    assert not undocumented, f"counterparts without a docstring: {undocumented}"
    # type hints on every method and property (the constructor's on its parameters)
    unhinted = [e["target"] for e in api["mapped"].values() if not e["hints"]]
    assert not unhinted, f"counterparts without type hints: {unhinted}"


def test_the_mapping_is_in_the_package_source():
    # the table the test reads is the package's own (a literal dict in cloth.py), not built at import
    tree = ast.parse((REPO / "python" / "hycloth" / "cloth.py").read_text())
    names = {t.id for node in tree.body if isinstance(node, ast.Assign) and isinstance(node.value, ast.Dict) for t in node.targets
             if isinstance(t, ast.Name)}
    assert {"C_API", "C_API_NOT_WRAPPED"} <= names


# ---- under mpiexec


def run_driver(tmp_path, ranks, scenarios):
    spec, out = tmp_path / "spec.json", tmp_path / "results.pickle"
    spec.write_text(json.dumps({"scenarios": scenarios}))
    proc = runs.run([DRIVER, spec, out], ranks, cwd=tmp_path, exe=[PYTHON])
    assert proc.returncode == 0, f"driver exited {proc.returncode}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    return pickle.loads(out.read_bytes()), proc


class Session:
    def __init__(self, ranks, tmp_path):
        self.dir = tmp_path
        self.outputs = [str(tmp_path / "a.h5"), str(tmp_path / "b.h5")]
        good, unused = tmp_path / "good.yaml", tmp_path / "unused.yaml"
        good.write_text("hc_nx: 5\nhc_ny: 6\nhc_effects: gravity,wind\nhc_wind_velocity: 0,1,0\n")
        unused.write_text("hc_nx: 5\nhc_ny: 6\nhc_wind_velocity: 0,1,0\n")
        forced = {"hc_nx": 6, "hc_ny": 6, "hc_mass": 2e-3, "hc_dt": 2e-3, "hc_output": "none", "ksp_rtol": 1e-12}
        scenarios = [
            ["alone", {"key": "a_alone", "options": CLOTH_A, "prefix": "a_", "steps": STEPS}],
            ["alone", {"key": "b_alone", "options": CLOTH_B, "prefix": "b_", "steps": STEPS}],
            ["alone", {"key": "b_unprefixed", "options": CLOTH_B, "prefix": None, "steps": STEPS}],
            ["together", {"first": [CLOTH_A, "a_"], "second": [CLOTH_B, "b_"], "steps": STEPS, "outputs": self.outputs}],
            ["prefix_isolation", {"prefix": "iso_"}],
            ["user_mesh", {"options": {"hc_nx": 7, "hc_ny": 5, "hc_dt": 2e-3, "ksp_rtol": 1e-12, "hc_pins": "top"}, "steps": 15,
                           "output": str(tmp_path / "grid.h5")}],
            *[["faces_mesh", {"key": f"faces_{name}", "options": {"hc_dt": 2e-3, "ksp_rtol": 1e-12, "hc_pin_indices": "0,1"},
                              "mesh": str(REPO / "meshes" / f"square_{name}.obj"), "steps": 15, "output": str(tmp_path / f"{name}.h5")}]
              for name in ("quad", "tri")],
            ["setters", {"options": {"hc_nx": 4, "hc_ny": 4, "hc_mass": 0.01, "hc_output": "none"}}],
            ["force_error", {"key": "error_everywhere", "options": {"hc_nx": 4, "hc_ny": 4, "hc_output": "none"}, "ranks_raising": list(range(ranks))}],
            ["force_error", {"key": "error_on_rank0", "options": {"hc_nx": 4, "hc_ny": 4, "hc_output": "none"}, "ranks_raising": [0]}],
            ["scene_keys", {"key": "scene_keys", "good": str(good), "unused": str(unused), "prefix": None}],
            ["scene_keys", {"key": "scene_keys_prefixed", "good": str(good), "unused": str(unused), "prefix": "s_"}],
        ]
        for integrator in ("explicit", "rk4", "implicit", "hybrid", "bdf2"):
            scenarios.append(["added_force", {"key": f"force_{integrator}", "options": {**forced, "hc_integrator": integrator},
                                              "gravity": GRAVITY, "extra": EXTRA, "steps": FORCE_STEPS}])
        self.results, self.proc = run_driver(tmp_path, ranks, scenarios)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return {ranks: Session(ranks, tmp_path_factory.mktemp(f"api_{ranks}rank")) for ranks in (1, 2)}


@pytest.fixture(params=[1, 2], ids=["1rank", "2ranks"])
def session(request, sessions):
    return sessions[request.param]


def test_driver_ran_at_the_rank_count(session, request):
    assert session.results["ranks"] == request.node.callspec.params["session"]


def test_two_prefixed_cloths_alive_at_once_step_as_each_alone(session):
    r = session.results
    both = r["together"]
    for key, alone in (("a", r["a_alone"]), ("b", r["b_alone"])):
        assert both[f"{key}_integrator"] == alone["integrator"] and both[f"{key}_particles"] == alone["particles"]
        assert both[f"{key}_ksp_type"] == alone["ksp_type"]
        assert len(both["frames"][key]) == STEPS
        for k, (x, y) in enumerate(zip(both["frames"][key], alone["frames"])):
            assert np.array_equal(x, y), f"cloth {key}, step {k + 1}: {np.abs(x - y).max()} from its run alone"
    # each read its own options: sizes, integrators, KSPs
    assert (r["a_alone"]["particles"], r["a_alone"]["integrator"], r["a_alone"]["ksp_type"]) == (64, "hybrid", "cg")
    assert (r["b_alone"]["particles"], r["b_alone"]["integrator"], r["b_alone"]["ksp_type"]) == (60, "implicit", "gmres")
    assert r["a_alone"]["ksp_prefix"] == "a_" and r["a_alone"]["options_prefix"] == "a_"


def test_a_prefix_changes_nothing_but_the_names(session):
    r = session.results
    assert r["b_unprefixed"]["options_prefix"] is None and r["b_unprefixed"]["ksp_prefix"] is None
    for k, (x, y) in enumerate(zip(r["b_unprefixed"]["frames"], r["b_alone"]["frames"])):
        assert np.array_equal(x, y), f"step {k + 1}"


def test_prefixed_options_come_and_go_with_their_cloth(session):
    both = session.results["together"]
    during = both["database_during"]
    assert (during["a_hc_nx"], during["b_hc_nx"], during["a_ksp_type"], during["b_ksp_type"]) == ("8", "6", "cg", "gmres")
    assert "hc_nx" not in during  # nothing without a prefix
    assert not [name for name in both["database_after"] if name.startswith(("a_", "b_"))], both["database_after"]
    # neither warned about the other's options (each answers for its prefix only), nor about its own
    assert not re.search(r"option -[ab]_\S+ .*was set but never used", session.proc.stdout), session.proc.stdout


def test_a_prefixed_output_file_records_its_own_options(session):
    for path, nx, ksp in zip(session.outputs, (8, 6), ("cg", "gmres")):
        with h5py.File(path, "r") as f:
            options, settings = h5_str(f.attrs["options"]), h5_str(f.attrs["settings"])
        assert f"-hc_nx {nx}" in options and f"-ksp_type {ksp}" in options, options
        assert not re.search(r"-[ab]_", options), options
        assert f"hc_nx {nx}\n" in settings, settings  # the values this cloth read, not the other's


def test_a_prefixed_cloth_sees_only_its_options(session):
    iso = session.results["prefix_isolation"]
    assert iso["particles"] == 32 * 4  # -hc_nx 5, set without the prefix, is not this cloth's
    assert iso["ksp_prefix"] == "iso_"
    assert "-hc_nx must be at least 2, not 1" in iso["error"] and "options prefix iso_" in iso["error"], iso["error"]
    assert not [name for name in iso["database_after"] if name.startswith("iso_")], iso["database_after"]
    # its unused option warned about (the fallback never ran), the other live cloth's not
    warnings = re.findall(r"WARNING: option -(\S+) .*was set but never used", session.proc.stdout)
    assert "iso_hc_fallback_ksp_max_it" in warnings and not [w for w in warnings if w.startswith("other_")], warnings


def test_a_given_mesh_steps_as_the_grid_it_copies(session):
    r = session.results["user_mesh"]
    assert r["given_counts"] == r["grid_counts"]
    difference = np.abs(r["given"] - r["grid"]).max()
    assert np.abs(r["grid"] - r["rest"]).max() > 1e-3  # the cloth moved
    assert difference <= 1e-12, f"the given mesh ends {difference} m from the grid's run"


@pytest.mark.parametrize("name,face_size", [("quad", 4), ("tri", 3)])
def test_faces_given_step_as_the_mesh_file_they_copy(session, name, face_size):
    r = session.results[f"faces_{name}"]
    assert r["face_size"] == face_size and r["given_counts"] == r["filed_counts"]
    assert np.abs(r["filed"] - r["rest"]).max() > 1e-3  # the cloth moved
    difference = np.abs(r["given"] - r["filed"]).max()
    assert difference <= 1e-12, f"the faces given end {difference} m from the mesh file's run"


def test_setters_and_getters(session):
    s = session.results["setters"]
    assert s["integrator"] == "rk4" and s["time_step"] == 2e-3 and s["requested_steps"] == 7
    assert s["time"] == pytest.approx(2e-3, rel=1e-15)
    assert s["mass_rows"] == 16 and s["mass_total"] == pytest.approx(0.16, rel=1e-14)


@pytest.mark.parametrize("integrator", ["explicit", "rk4", "implicit", "hybrid", "bdf2"])
def test_a_force_of_m_g_is_more_gravity(session, integrator):
    r = session.results[f"force_{integrator}"]
    ref, forced = r["reference"], r["forced"]
    moved = np.abs(ref["frames"][-1] - r["x0"]).max()
    assert moved > 0.02
    for k, (x, y) in enumerate(zip(forced["frames"], ref["frames"])):
        assert np.abs(x - y).max() <= 1e-12, f"step {k + 1}: {np.abs(x - y).max()} m from -hc_gravity"
    calls = r["calls"]
    assert calls[0] == calls[1] >= FORCE_STEPS, f"calls per rank (min, max): {calls}"  # every rank, every evaluation
    # its work is the run's external work (the gravity run has none): at least the force's work
    # m g' . (x_N - x_0) over the particles (uniform masses), as work.c credits h max(P_start, P_end)
    work = 2e-3 * float(np.sum((ref["frames"][-1] - r["x0"]) @ np.asarray(EXTRA)))
    assert ref["stats"]["external_work"] == 0
    assert work > 0 and forced["stats"]["external_work"] >= work * (1 - 1e-9)
    assert forced["stats"]["external_work"] <= 1.5 * work, (forced["stats"]["external_work"], work)


def test_an_exception_in_the_force_comes_out_of_step(session):
    everywhere = session.results["error_everywhere"]["all"]
    assert all(raised == "ZeroDivisionError" and "raised in the force at t = 0" in message for raised, message in everywhere), everywhere
    on_rank0 = session.results["error_on_rank0"]["all"]
    assert on_rank0[0][0] == "ZeroDivisionError"
    for raised, message in on_rank0[1:]:
        assert raised == "Error" and "failed on another rank" in message, on_rank0


@pytest.mark.parametrize("key", ["scene_keys", "scene_keys_prefixed"])
def test_check_scene_keys_finds_a_key_the_cloth_did_not_use(session, key):
    r = session.results[key]
    assert r["good_particles"] == r["unused_particles"] == 30  # the scene's 5 x 6, under the prefix too
    assert r["good"] is None, r["good"]
    assert "unused.yaml" in r["unused"] and "hc_wind_velocity" in r["unused"] and "not used" in r["unused"], r["unused"]
