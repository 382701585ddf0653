"""hycloth.runs, the runner of the scripts and the tests: a run that succeeds and one that fails
with a PETSc error, at 1 and 2 ranks and without mpiexec; the error parser on the cases it was
made for; -log_view's Python format read without executing it; the defaults from -help."""
import subprocess

import pytest
from hycloth import runs

SMALL = ["-hc_nx", 8, "-hc_ny", 8, "-hc_steps", 6, "-hc_output_every", 2]


@pytest.mark.parametrize("ranks", [None, 1, 2])
def test_a_run_that_succeeds(tmp_path, ranks):
    result = runs.run(SMALL, ranks, cwd=tmp_path, output=tmp_path / "ok.h5", check=True)
    assert result.returncode == 0 and result.ok and result.error_message == []
    assert result.args == [str(a) for a in SMALL] + ["-hc_output", str(tmp_path / "ok.h5")]
    assert result.command[:3] == (["mpiexec", "-n", str(ranks)] if ranks else [str(runs.executable()), *result.args[:2]])
    assert result.command[-len(result.args):] == result.args
    assert result.output == tmp_path / "ok.h5" and result.output.exists()
    with result:
        assert result.results.complete and result.results.particles == 64
        assert list(result.results.steps) == [0, 2, 4, 6]
        assert result.results.ranks == (ranks or 1)


def test_the_output_is_read_from_the_arguments(tmp_path):
    result = runs.run(SMALL + ["-hc_output", "named.h5"], None, cwd=tmp_path)
    assert result.output == tmp_path / "named.h5" and result.output.exists()
    result = runs.run(SMALL + ["-hc_output", "none"], None, cwd=tmp_path)
    assert result.ok and result.output is None
    with pytest.raises(FileNotFoundError):
        result.results
    # not named: the file the run says it wrote, here the default's
    result = runs.run(SMALL, None, cwd=tmp_path, check=True)
    assert result.output == tmp_path / runs.option_defaults()["hc_output"] and result.output.exists()
    scene = tmp_path / "scene.yaml"
    scene.write_text("hc_nx: 4\nhc_ny: 4\nhc_steps: 2\nhc_output: from_scene.h5\n")
    result = runs.run(["-options_file_yaml", scene], 2, cwd=tmp_path, check=True)
    assert result.output == tmp_path / "from_scene.h5" and result.results.particles == 16
    result.close()


@pytest.mark.parametrize("ranks", [None, 1, 2])
def test_a_run_that_fails_with_a_petsc_error(tmp_path, ranks):
    result = runs.run(SMALL + ["-hc_dt", "nan"], ranks, cwd=tmp_path, output=tmp_path / "bad.h5")
    assert result.returncode != 0 and not result.ok
    assert "-hc_dt must be a finite positive number, not nan." in result.error_message
    assert result.error_line.endswith(": -hc_dt must be a finite positive number, not nan.")
    assert not result.output.exists()
    with pytest.raises(runs.RunError) as caught:
        result.check()
    assert caught.value.returncode == result.returncode and "-hc_dt" in str(caught.value) and "--- stderr" in str(caught.value)
    with pytest.raises(runs.RunError):
        runs.run(SMALL + ["-hc_dt", "nan"], ranks, cwd=tmp_path, check=True)


def test_the_executable_comes_from_the_argument_or_the_environment(tmp_path, monkeypatch):
    link = tmp_path / "other-hycloth"
    link.symlink_to(runs.executable())
    monkeypatch.setenv("HYCLOTH_EXE", str(link))
    assert runs.executable() == link
    result = runs.run(SMALL + ["-hc_output", "none"], None, cwd=tmp_path, check=True)
    assert result.command[0] == str(link)
    assert runs.command(["-x"], 2, exe="/elsewhere/hycloth") == ["mpiexec", "-n", "2", "/elsewhere/hycloth", "-x"]
    monkeypatch.delenv("HYCLOTH_EXE")
    assert runs.executable() == runs.REPO / "build" / "hycloth"


def test_open_mpi_variables_are_set_only_where_unset(monkeypatch):
    monkeypatch.delenv("OMPI_ALLOW_RUN_AS_ROOT", raising=False)
    monkeypatch.setenv("OMPI_MCA_rmaps_base_oversubscribe", "0")
    env = runs.environment({"HYCLOTH_TEST_VARIABLE": 3, "HOME": None})
    assert env["OMPI_ALLOW_RUN_AS_ROOT"] == "1" and env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] == "1"
    assert env["OMPI_MCA_rmaps_base_oversubscribe"] == "0"
    assert env["HYCLOTH_TEST_VARIABLE"] == "3" and "HOME" not in env


def test_a_run_past_its_timeout_raises(tmp_path):
    with pytest.raises(subprocess.TimeoutExpired):
        runs.run(["-hc_steps", 10 ** 7, "-hc_output", "none"], None, cwd=tmp_path, timeout=0.5)


# -- the error parser, on the texts it must get right

BANNER = "--------------------- Error Message --------------------------------------------------------------"


def test_the_error_message_is_the_lines_between_the_banner_and_the_link():
    text = "\n".join(["step 3 of 10", f"[0]PETSC ERROR: {BANNER}", "[0]PETSC ERROR: Missing or incorrect user input",
                      "[0]PETSC ERROR: -hc_dt must be positive", "[0]PETSC ERROR: See https://petsc.org/release/faq/ for trouble shooting.",
                      "[0]PETSC ERROR: Petsc Release Version 3.18.5", "[0]PETSC ERROR: #1 ClothSetFromOptions() at src/cloth.c:1",
                      "[0]PETSC ERROR: ----------------End of Error Message -------send entire error message to petsc-maint@mcs.anl.gov----------"])
    assert runs.petsc_error_message(text) == ["Missing or incorrect user input", "-hc_dt must be positive"]
    assert runs.petsc_error_line(text) == "Missing or incorrect user input: -hc_dt must be positive"
    assert runs.petsc_error_reports(text) == [["Missing or incorrect user input", "-hc_dt must be positive"]]
    assert runs.petsc_error_message("no error here\n") == []
    assert runs.petsc_error_line("no error here\nthe last line\n") == "the last line"


def test_the_unused_options_are_left_out():
    """PETSc lists unused options inside the report; they repeat the command line, so any
    failure would pass for the one under test."""
    text = "\n".join([f"[0]PETSC ERROR: {BANNER}", "[0]PETSC ERROR: the message",
                      "[0]PETSC ERROR: WARNING! There are option(s) set that were not used! Could be the program crashed",
                      "[0]PETSC ERROR: Option left: name:-hc_bogus value: the message",
                      "[0]PETSC ERROR: See https://petsc.org/release/faq/"])
    assert runs.petsc_error_message(text) == ["the message"]


def test_the_prefix_is_found_after_a_progress_line():
    """Rank 0's progress line has no newline of its own: the report's first line follows it."""
    text = f"\rstep 7 of 2000, 3 s left[0]PETSC ERROR: {BANNER}\n[0]PETSC ERROR: the message\n[0]PETSC ERROR: See https://petsc.org/\n"
    assert runs.petsc_error_message(text) == ["the message"]


def test_an_open_mpi_abort_notice_inside_the_banner_line():
    """Open MPI's MPI_ABORT notice, printed as another rank aborts, can come between the prefix
    and the rest of the banner line."""
    text = "\n".join(["[1]PETSC ERROR: " + "-" * 74, "MPI_ABORT was invoked on rank 0 in communicator MPI_COMM_WORLD", "-" * 74,
                      BANNER, "[1]PETSC ERROR: the message", "[1]PETSC ERROR: See https://petsc.org/"])
    assert runs.petsc_error_message(text) == ["the message"]


def test_every_rank_s_report_is_kept():
    report = [f"[{{r}}]PETSC ERROR: {BANNER}", "[{r}]PETSC ERROR: message of rank {r}", "[{r}]PETSC ERROR: See https://petsc.org/"]
    text = "\n".join(line.format(r=r) for r in (0, 1) for line in report)
    assert runs.petsc_error_message(text) == ["message of rank 0", "message of rank 1"]
    assert runs.petsc_error_reports(text) == [["message of rank 0"], ["message of rank 1"]]
    assert runs.petsc_error_line(text) == "message of rank 0"


# -- -log_view

@pytest.mark.parametrize("ranks", [1, 2])
def test_log_view_gives_each_event_per_stage(tmp_path, ranks):
    steps = 5
    result = runs.run(["-hc_nx", 8, "-hc_ny", 8, "-hc_steps", steps, "-hc_output", "none"], ranks, cwd=tmp_path, log_view="log.py", check=True)
    log = result.log_view
    assert log.size == ranks and result.log_path == tmp_path / "log.py"
    assert {"Main Stage", "Cloth first step", "Cloth steps"} <= set(log.stages)
    assert len(log.events("Cloth steps")["ClothStep"]) == ranks
    assert log.time("ClothStep", "Cloth steps") > 0 and log.time("ClothStep", "Cloth first step") > 0
    assert log.count("ClothStep", "Cloth steps") == steps - 1 and log.count("ClothStep", "Cloth first step") == 1
    assert log.time("ClothStep", "Cloth steps", reduce=min) <= log.time("ClothStep", "Cloth steps")
    assert log.count("ClothStep", "Main Stage") == 0
    assert log.time("ClothForces", "Cloth steps") > 0
    assert log.time("ClothEffect_wind", "Cloth steps") == 0.0  # an effect the scene does not name has no event
    assert log.count("ClothEffect_gravity", "Cloth steps") > 0
    assert "VecScatterEnd" in log.events("Main Stage")  # PETSc pads some names: stripped
    assert len(log.totals["Times"]) == ranks and min(log.totals["Times"]) > 0
    with pytest.raises(KeyError):
        log.events("No such stage")


def test_log_view_is_parsed_not_executed(tmp_path):
    marker = tmp_path / "ran"
    for text in (f"size = 1\nStages = {{}}\nopen({str(marker)!r}, 'w')\n",
                 f"size = __import__('os').system('touch {marker}')\nStages = {{}}\n",
                 "size = 1\nStages = {}\nimport os\n",
                 "size = 1\nStages = {}\nStages[len('x')] = {}\n",
                 "size = 1\n"):
        with pytest.raises(runs.LogViewError):
            runs.parse_log_view(text)
    assert not marker.exists()
    log = runs.parse_log_view('size = 1\nLocalTimes = {}\nLocalTimes[0] = 2.5\nStages = {}\nStages["S"] = {}\n'
                              'Stages["S"]["E  "] = {}\nStages["S"]["E  "][0] = {"count" : 3, "time" : 0.5}\n')
    assert log.time("E", "S") == 0.5 and log.count("E", "S") == 3 and log.totals == {"Times": [2.5]}


# -- the defaults, from -help

def test_help_gives_the_defaults():
    defaults = runs.option_defaults()
    assert defaults["hc_dt"] == "0.001" and float(defaults["hc_dt"]) == 0.001
    assert defaults["hc_integrator"] == "hybrid"
    assert defaults["hc_steps"] == "2000"  # the help run sets -hc_steps 1: its default still shows
    assert defaults["hc_nx"] == "32" and float(defaults["hc_ks"]) == 25 and float(defaults["hc_kd"]) == 0.005
    assert defaults["hc_monitor"] == "FALSE" and defaults["hc_aij_fill"] == "TRUE"
    assert defaults["hc_output"] == "hycloth.h5" and defaults["hc_checkpoint"] == ""
    assert defaults["ksp_type"] == "richardson" and defaults["pc_type"] == "sor"
    assert defaults["hc_gravity"] is None  # an array: -help shows only its first value
    assert "hc_wind_coefficient" not in defaults  # an effect's options show only when the scene names it
    assert float(runs.option_defaults(["-hc_effects", "wind"])["hc_wind_coefficient"]) == 0.5


def test_help_lines_of_every_kind():
    text = "\n".join([
        " -log_view [:filename:[format]]: logging objects and events",  # PETSc's generic list: no default
        "  -hc_integrator <now rk4 : formerly hybrid> Time integrator (choose one of) explicit rk4 implicit hybrid (ClothSetIntegrator)",
        "  -hc_dt <0.5 : 0.001>: Time step h (s) (ClothSetTimeStep)",
        "  -hc_nx <now 4 : formerly 32>: Grid particles along the width ()",
        "  -hc_monitor: <FALSE : TRUE> Print a line per output step ()",
        "  -hc_checkpoint <now  : formerly >: Checkpoint file ()",
        "  -hc_gravity <0.>: Gravitational acceleration gx,gy,gz (m/s^2) ()",
        "  -hc_effects <string1,string2,...>: Effects the scene calls for ()",
        "    -pc_sor_symmetric: SSOR, not SOR (PCSORSetSymmetric)",
        "  -hc_dt <7 : 7>: printed again: the first line counts",
    ])
    options = runs.parse_help(text)
    assert {name: (o.default, o.current) for name, o in options.items()} == {
        "hc_integrator": ("hybrid", "rk4"), "hc_dt": ("0.001", "0.5"), "hc_nx": ("32", "4"), "hc_monitor": ("FALSE", "TRUE"),
        "hc_checkpoint": ("", ""), "hc_gravity": (None, "0."), "hc_effects": (None, "string1,string2,...")}
    assert options["hc_dt"].description == "Time step h (s) (ClothSetTimeStep)"
