"""`pip install` of the repository into a fresh virtual environment, as docs/python.md ("Set-up")
tells a user: `/usr/bin/python3 -m venv --system-site-packages VENV` (which sees Debian's
petsc4py, mpi4py, h5py, numpy), then `VENV/bin/pip install REPO`, with pip's build isolation (its
default; scripts/setup's editable install into build/venv, which every other test uses, is the
--no-build-isolation route). The build goes into a directory of its own under the test's
temporary directory, so ./build is not touched. Then, in that venv: a Cloth steps from Python, and
its energies are the repository build's; the `hycloth` command on the venv's PATH runs under
mpiexec at 2 ranks and writes its HDF5 file; everything is imported and loaded from the venv's
site-packages, nothing from the repository, and no .pth file of ours is there.

The install builds the whole library (about two minutes here, most of this module's time); pip
takes scikit-build-core, meshio and its dependencies from its cache after the first run."""
import json
import os
import re
import shutil
import subprocess
import sysconfig
from pathlib import Path

import h5py
import pytest

from hycloth import runs

REPO = runs.REPO
INSTALL_TIMEOUT = 1200  # seconds: the build of the whole library on a slow machine
TIMEOUT = 300


def clean_environment(venv=None):
    """The tests' environment without what would point a child at the repository (PYTHONPATH,
    HYCLOTH_EXE) or at another venv; with `venv`, its bin/ first on PATH, as if activated."""
    env = runs.environment({"PYTHONPATH": None, "HYCLOTH_EXE": None, "VIRTUAL_ENV": None, "PYTHONHOME": None})
    if venv is not None:
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A fresh venv with the repository pip-installed into it (not editable)."""
    root = tmp_path_factory.mktemp("install")
    venv = root / "venv"
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(venv)], check=True, timeout=TIMEOUT)
    proc = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--disable-pip-version-check",
                           f"--config-settings=build-dir={root / 'build'}", str(REPO)],
                          cwd=root, env=clean_environment(), stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=INSTALL_TIMEOUT)
    assert proc.returncode == 0, f"pip install failed\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    return venv


def site_packages(venv):
    return Path(sysconfig.get_path("platlib", vars={"base": str(venv), "platbase": str(venv)}))


def venv_python(venv, code, cwd, ranks=None):
    """Runs `code` with the venv's interpreter (under mpiexec with `ranks`) in `cwd`; its stdout's
    last line, parsed as JSON."""
    line = [str(venv / "bin" / "python"), "-c", code]
    if ranks is not None:
        line = ["mpiexec", "-n", str(ranks)] + line
    proc = subprocess.run(line, cwd=cwd, env=clean_environment(venv), stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


WHERE = """
import json, sys, hycloth
from hycloth import runs
loaded = sorted(m for m in ("petsc4py", "mpi4py", "h5py") if m in sys.modules)
from hycloth import cloth
print(json.dumps({"package": hycloth.__file__, "bindings": cloth._bindings.__file__, "loaded": loaded,
                  "executable": str(runs.executable()), "in_repository": runs.IN_REPOSITORY, "version": __import__(
                  "importlib.metadata").metadata.version("hycloth")}))
"""


def test_the_package_is_the_installed_copy(venv, tmp_path):
    site = site_packages(venv)
    where = venv_python(venv, WHERE, tmp_path)
    assert Path(where["package"]) == site / "hycloth" / "__init__.py"
    assert Path(where["bindings"]).parent == site / "hycloth"
    assert where["loaded"] == []  # `import hycloth` alone loads neither MPI nor h5py
    assert where["version"] == "0.1"  # CMakeLists.txt's project(hycloth VERSION 0.1)
    # runs.py outside a repository: the package's own executable, the one the console command runs
    assert where["in_repository"] is False and Path(where["executable"]) == site / "hycloth" / "bin" / "hycloth"
    # the compiled part is in the package and loads its libraries from there and the system, none from the repository
    for binary in (site / "hycloth" / "bin" / "hycloth", Path(where["bindings"])):
        ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, check=True).stdout
        found = dict(re.findall(r"^\s*(\S+) => (\S+)", ldd, re.M))
        assert Path(found["libhycloth.so"]).resolve() == site / "hycloth" / "libhycloth.so", ldd
        assert "not found" not in ldd and str(REPO) not in ldd, ldd
    # Debian's h5py is the one imported (pip must not have put PyPI's, with its own HDF5, in front of it)
    assert not list(site.glob("h5py*")), sorted(p.name for p in site.iterdir())
    # no path file of ours: pip's install is the whole story (scikit-build-core's editable
    # finder is not there either, this install being a regular one)
    pth = [p.name for p in site.glob("*.pth") if "hycloth" in p.name or str(REPO) in p.read_text()]
    assert pth == []
    installed = {p.relative_to(site / "hycloth").as_posix() for p in (site / "hycloth").rglob("*") if p.is_file()}
    assert {"__init__.py", "cloth.py", "runs.py", "results.py", "command.py", "libhycloth.so", "bin/hycloth"} <= installed
    assert not any(name.endswith(".pyx") for name in installed)


CLOTH = """
import json, hycloth
with hycloth.Cloth(options={"hc_nx": 8, "hc_ny": 8, "hc_steps": 3, "hc_output": "none"}) as cloth:
    stats = []
    for _ in range(3):
        cloth.step()
        stats.append(cloth.stats())
    x = cloth.get_positions(gather=True)
    if cloth.comm.rank == 0:
        print(json.dumps({"particles": cloth.particles, "step": cloth.step_number, "time": cloth.time,
                          "stats": stats, "lowest": float(x[:, 2].min()), "highest": float(x[:, 2].max())}))
"""


def test_a_cloth_steps_from_python_as_the_repository_build_does(venv, tmp_path):
    installed = venv_python(venv, CLOTH, tmp_path, ranks=2)
    assert installed["particles"] == 64 and installed["step"] == 3
    assert installed["time"] == pytest.approx(3 * float(runs.option_defaults()["hc_dt"]), rel=1e-12)
    assert [s["step"] for s in installed["stats"]] == [1, 2, 3]
    assert all(s["kinetic_energy"] > 0 for s in installed["stats"])  # released from rest, it falls
    assert installed["lowest"] < installed["highest"]
    # the same steps with the repository's build (build/venv, scripts/setup's editable install)
    proc = subprocess.run(["mpiexec", "-n", "2", str(runs.PYTHON), "-c", CLOTH], cwd=tmp_path, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    repository = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("kinetic_energy", "potential_energy", "implicit_particles"):
        assert [s[key] for s in installed["stats"]] == pytest.approx([s[key] for s in repository["stats"]], rel=1e-12), key
    assert installed["lowest"] == pytest.approx(repository["lowest"], rel=1e-12)


def test_the_console_command_runs_under_mpiexec(venv, tmp_path):
    env = clean_environment(venv)
    assert Path(shutil.which("hycloth", path=env["PATH"])) == venv / "bin" / "hycloth"
    # as an activated venv's user types it: mpiexec finds `hycloth` on PATH
    proc = subprocess.run(["mpiexec", "-n", "2", "hycloth", "-hc_nx", "8", "-hc_ny", "8", "-hc_steps", "3",
                           "-hc_output_every", "1", "-hc_output", "run.h5"],
                          cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
    assert runs.WROTE.search(proc.stdout), proc.stdout
    with h5py.File(tmp_path / "run.h5", "r") as f:
        assert f.attrs["complete"] == 1
        assert sorted(f["steps"])[-1] == "000003"
        assert list(f["stats"]["step"]) == [1, 2, 3]
    # the brief's line, output none: nothing written, exit 0
    proc = subprocess.run(["mpirun", "-n", "2", "hycloth", "-hc_nx", "8", "-hc_steps", "3", "-hc_output", "none"],
                          cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    # a bad option's error is the executable's, with its exit status, through the command's exec
    proc = subprocess.run([str(venv / "bin" / "hycloth"), "-hc_nx", "-3", "-hc_output", "none"],
                          cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode != 0 and "-hc_nx" in " ".join(runs.petsc_error_message(proc.stdout + proc.stderr))
    # and the installed package reads what it wrote (python -m hycloth info)
    proc = subprocess.run([str(venv / "bin" / "python"), "-m", "hycloth", "info", "run.h5"],
                          cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "64 particles" in proc.stdout and "on 2 rank(s)" in proc.stdout, proc.stdout
