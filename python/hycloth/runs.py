"""hycloth.runs: run the hycloth executable and read what it says.

The one place the scripts and the tests start `build/hycloth`, and the one reader of each thing
it prints that they look at:

    result = runs.run(["-hc_nx", 8, "-hc_steps", 20], ranks=2, cwd=work, output=work / "x.h5")
    result.returncode, result.stdout, result.stderr, result.args
    result.error_message        # PETSc's error report, its message lines (petsc_error_message)
    result.results              # the output file through hycloth.open, opened on first use
    result.log_view             # -log_view's Python format, parsed without exec (run(..., log_view=path))
    runs.option_defaults()      # the executable's defaults, read from its -help

Which executable: the `exe` argument, else the environment variable HYCLOTH_EXE, else
build/hycloth of the repository this package sits in (python/hycloth/ -> the top directory),
else, for an installed package (pip install), the package's own executable, the one its `hycloth`
console command runs (hycloth.command), else a `hycloth` beside sys.executable or on PATH.
`ranks=N` runs it under `mpiexec -n N`; `ranks=None` runs it directly (an MPI singleton). Open
MPI's variables for running as root and for more ranks than cores are set in the child's
environment when they are not set already; stdin is /dev/null; a run that takes longer than its
timeout raises subprocess.TimeoutExpired.

Reading and parsing need no MPI, and importing this module starts nothing."""
import ast
import functools
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# the package is the repository's python/hycloth/ (an editable install, or sources on sys.path),
# not an installed copy in site-packages/hycloth/, whose REPO is no repository
IN_REPOSITORY = (REPO / "CMakeLists.txt").is_file()
PYTHON = REPO / "build" / "venv" / "bin" / "python"  # the interpreter scripts/setup makes
TIMEOUT = 300  # seconds: the default timeout of a run
# what a run that finished its output file prints (src/output.c)
WROTE = re.compile(r"^Wrote (.+) and (.+) \(\d+ frames\)$", re.M)

# Open MPI refuses to run as root, and to put more ranks than cores, without these
OPEN_MPI_DEFAULTS = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
                     "OMPI_MCA_rmaps_base_oversubscribe": "1"}


def executable(exe=None):
    """The executable to run: `exe`, else $HYCLOTH_EXE, else build/hycloth in the repository,
    else the installed package's own (hycloth/bin/hycloth), else `hycloth` beside sys.executable
    (a venv's bin/), else the one on PATH (as a path, existing or not)."""
    if exe is not None:
        return Path(exe)
    if os.environ.get("HYCLOTH_EXE"):
        return Path(os.environ["HYCLOTH_EXE"])
    if IN_REPOSITORY:
        return REPO / "build" / "hycloth"
    from .command import installed_executable
    installed = installed_executable()
    if installed is not None:
        return installed
    beside = Path(sys.executable).parent / "hycloth"
    return beside if beside.exists() else Path(shutil.which("hycloth") or beside)


def command(args=(), ranks=1, exe=None):
    """The command line that runs the executable with `args` (any values; made str) on `ranks`
    ranks under mpiexec, or directly with ranks=None. `exe` may also be a list, the program and
    its first arguments (e.g. [python, driver.py], or ["bash", "-c", script])."""
    program = [str(a) for a in exe] if isinstance(exe, (list, tuple)) else [str(executable(exe))]
    line = program + [str(a) for a in args]
    return line if ranks is None else ["mpiexec", "-n", str(ranks)] + line


def environment(env=None):
    """The environment of a run: os.environ, then `env` (a dict; a value of None removes the
    variable), then Open MPI's root and oversubscribe variables where still unset."""
    merged = dict(os.environ)
    for name, value in (env or {}).items():
        if value is None:
            merged.pop(name, None)
        else:
            merged[name] = str(value)
    for name, value in OPEN_MPI_DEFAULTS.items():
        merged.setdefault(name, value)
    return merged


def last_option(args, name):
    """The value of the last `-name value` in an argument list, or None."""
    args = [str(a) for a in args]
    value = None
    for k, a in enumerate(args[:-1]):
        if a == f"-{name}":
            value = args[k + 1]
    return value


class RunError(subprocess.CalledProcessError):
    """A run that exited non-zero where it had to succeed (run(..., check=True)); its text shows
    the command line and everything the run printed."""

    def __init__(self, result):
        super().__init__(result.returncode, result.command, result.stdout, result.stderr)
        self.result = result

    def __str__(self):
        return self.result.describe()


@dataclass
class Result:
    """One finished run of the executable.

    args: the executable's arguments (str); command: the whole command line run; cwd: where it
    ran; returncode, stdout, stderr: as the process left them (text; undecodable bytes
    replaced); output: the HDF5 output file, made absolute against cwd: the one -hc_output in
    args names, whether or not the run got to write it (None for -hc_output none), else the one
    the run says it wrote (its "Wrote FILE and ..." line: a scene file's hc_output, or the
    default), else None; log_path: the -log_view Python file, with run(..., log_view=path)."""
    args: list
    command: list
    cwd: Path
    returncode: int
    stdout: str
    stderr: str
    output: Path = None
    log_path: Path = None
    _results: object = field(default=None, repr=False, compare=False)
    _log_view: object = field(default=None, repr=False, compare=False)

    @property
    def ok(self):
        return self.returncode == 0

    @property
    def text(self):
        """stdout, then stderr: where PETSc's error report is looked for."""
        return self.stdout + self.stderr

    @property
    def error_message(self):
        """The message lines of PETSc's error report(s) in the run's output (petsc_error_message)."""
        return petsc_error_message(self.text)

    @property
    def error_line(self):
        """The first PETSc error report on one line, "class: message", or the last line printed."""
        return petsc_error_line(self.text)

    def describe(self):
        """The command line, the exit status and everything the run printed, for a failure."""
        return (f"{' '.join(self.command)} exited {self.returncode}\n"
                f"--- stdout\n{self.stdout}\n--- stderr\n{self.stderr}")

    def check(self):
        """The result itself, or RunError when the run exited non-zero."""
        if self.returncode != 0:
            raise RunError(self)
        return self

    @property
    def results(self):
        """The output file through hycloth.open (allow_incomplete=True: a run that failed part way
        leaves a readable file), opened on first use and kept open until close()."""
        if self._results is None:
            if self.output is None:
                raise FileNotFoundError(f"the run wrote no output file: {' '.join(self.command)}")
            from .results import open as open_results
            self._results = open_results(self.output, allow_incomplete=True)
        return self._results

    def close(self):
        """Closes the output file if results opened it (so that another run may write it)."""
        if self._results is not None:
            self._results.close()
            self._results = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def log_view(self):
        """The run's -log_view, parsed (LogView); needs run(..., log_view=path)."""
        if self._log_view is None:
            if self.log_path is None:
                raise ValueError("the run was not asked for -log_view: run(..., log_view=path)")
            self._log_view = read_log_view(self.log_path)
        return self._log_view


def run(args=(), ranks=1, cwd=None, exe=None, timeout=TIMEOUT, env=None, check=False, output=None, log_view=None):
    """Runs the executable with `args` and returns its Result.

    ranks: the number of MPI ranks under mpiexec, or None to run the executable directly.
    cwd: the working directory (default: this process's); the executable writes hycloth.h5 there
    unless told otherwise. exe: the executable, or a list (see command()). timeout: seconds, or
    None for none (subprocess.TimeoutExpired past it). env: variables over os.environ (see
    environment()). check: raise RunError on a non-zero exit. output: a path (relative ones from
    cwd, as the executable sees them), added to the arguments as -hc_output (without it, see
    Result.output). log_view: a path (likewise), added as
    -log_view :path:ascii_info_detail (PETSc's Python format; Result.log_view)."""
    cwd = Path(cwd).absolute() if cwd is not None else Path.cwd()
    args = [str(a) for a in args]
    if output is not None:
        args += ["-hc_output", str(output)]
    if log_view is not None:
        log_view = cwd / log_view
        args += ["-log_view", f":{log_view}:ascii_info_detail"]
    line = command(args, ranks, exe)
    proc = subprocess.run(line, cwd=cwd, env=environment(env), stdin=subprocess.DEVNULL, capture_output=True,
                          text=True, errors="replace", timeout=timeout)
    named = last_option(args, "hc_output")
    if named is None:
        wrote = WROTE.search(proc.stdout)
        named = wrote[1] if wrote else "none"
    result = Result(args=args, command=line, cwd=cwd, returncode=proc.returncode, stdout=proc.stdout, stderr=proc.stderr,
                    output=None if named == "none" else cwd / named, log_path=log_view)
    return result.check() if check else result


# -- PETSc's error report

def petsc_error_reports(text):
    """PETSc's error reports in `text`, each as the list of its message lines (see
    petsc_error_message): a report starts at an "Error Message" banner met outside one; reports
    with no message line are left out. (PETSc's closing "---End of Error Message---" line counts
    as a banner too, as it always has here: it adds no line by itself.)"""
    reports, inside = [], False
    for line in text.splitlines():
        m = re.search(r"\[\d+\]PETSC ERROR: ?(.*)", line)
        if not m:
            # Open MPI's MPI_ABORT notice, printed as another rank aborts, can come between the
            # prefix and the rest of the banner line
            if not inside and re.match(r"-+ Error Message -+", line):
                reports.append([])
                inside = True
            continue
        body = m.group(1)
        if "Error Message" in body and body.startswith("-"):
            if not inside:
                reports.append([])
            inside = True
        elif body.startswith("See https://petsc.org"):
            inside = False
        elif inside and not body.startswith(("WARNING! There are option(s)", "Option left:")):
            reports[-1].append(body)
    return [report for report in reports if report]


def petsc_error_message(text):
    """The message lines of PETSc's error report(s) in `text`, without the "[r]PETSC ERROR: "
    prefixes: the lines between the "Error Message" banner and the "See https://petsc.org" line,
    less PETSc's list of unused options (which repeats options and values from the command line
    and so would let any failure pass for the one under test). A line may start with the end of
    the progress line (rank 0's stdout is a terminal under mpiexec, and that line has no newline
    of its own), so the prefix is looked for anywhere in it."""
    return [line for report in petsc_error_reports(text) for line in report]


def petsc_error_line(text):
    """The first error report's non-empty lines joined by ": " (its class, then its message, e.g.
    "Floating point exception: Step 67 ..."), for a table; without a report, the last line of
    `text`, or "" when it is empty."""
    reports = petsc_error_reports(text)
    line = ": ".join(body.strip() for body in (reports[0] if reports else []) if body.strip())
    return line or (text.strip().splitlines()[-1] if text.strip() else "")


# -- -log_view

class LogViewError(ValueError):
    """A -log_view file that is not the plain assignments PETSc's Python format writes."""


def parse_log_view(text):
    """PETSc's -log_view :file:ascii_info_detail output (a Python file of assignments such as
    `Stages["Cloth steps"]["ClothStep"][0] = {"count" : 4, "time" : 6.5e-05, ...}`) as a LogView.
    Nothing in it is executed: each statement must be an assignment of a literal to a name or to
    a subscript of one by literal keys, or LogViewError is raised."""
    try:
        tree = ast.parse(text)
    except SyntaxError as e:
        raise LogViewError(f"not PETSc's Python log format: {e}") from None
    names = {}
    for node in tree.body:
        try:
            if not (isinstance(node, ast.Assign) and len(node.targets) == 1):
                raise ValueError("not a single assignment")
            value = ast.literal_eval(node.value)
            keys, target = [], node.targets[0]
            while isinstance(target, ast.Subscript):
                keys.append(ast.literal_eval(target.slice))
                target = target.value
            if not isinstance(target, ast.Name):
                raise ValueError("the target is not a name or its subscript")
            if not keys:
                names[target.id] = value
                continue
            container = names[target.id]
            for key in reversed(keys[1:]):
                container = container[key]
            container[keys[0]] = value
        except (ValueError, KeyError, TypeError) as e:
            raise LogViewError(f"line {node.lineno}: {ast.get_source_segment(text, node)!r}: {e}") from None
    if "Stages" not in names or "size" not in names:
        raise LogViewError("no Stages or size: not PETSc's Python log format")
    return LogView(names)


def read_log_view(path):
    """parse_log_view of a file."""
    return parse_log_view(Path(path).read_text())


class LogView:
    """A run's -log_view: size (ranks); stages: {stage: {event: [per rank {"count", "time",
    "syncTime", "numMessages", "messageLength", "numReductions", "flop"}]}} (event names stripped of
    PETSc's padding; each stage also has "summary"); totals: {"Times", "Flop", ...: [per rank]}
    (PETSc's Local* values). The stages hycloth makes: "Main Stage" (set-up), "Cloth first step"
    (the first step, which builds the matrix), "Cloth steps" (every other step)."""

    def __init__(self, names):
        self.size = int(names["size"])
        self.stages = {stage: {event.strip(): [per_rank[r] for r in sorted(per_rank)] for event, per_rank in events.items()}
                       for stage, events in names["Stages"].items()}
        self.totals = {name[len("Local"):]: [values[r] for r in sorted(values)]
                       for name, values in names.items() if name.startswith("Local") and isinstance(values, dict)}

    def events(self, stage):
        """{event: [per rank]} of a stage (KeyError for a stage the run did not have)."""
        return self.stages[stage]

    def per_rank(self, event, stage, key):
        """[event's `key` on each rank], or None when the stage has no such event (an effect the
        scene does not name has none)."""
        ranks = self.events(stage).get(event)
        return None if ranks is None else [r[key] for r in ranks]

    def time(self, event, stage, reduce=max):
        """The event's time (s) in the stage, over ranks by `reduce` (the slowest rank's by
        default); 0.0 when the stage has no such event."""
        values = self.per_rank(event, stage, "time")
        return 0.0 if values is None else reduce(values)

    def count(self, event, stage, reduce=max):
        """How many times the event ran in the stage (over ranks by `reduce`); 0 when absent."""
        values = self.per_rank(event, stage, "count")
        return 0 if values is None else reduce(values)


# -- the executable's option defaults, from -help

@dataclass(frozen=True)
class HelpOption:
    """One option as `hycloth -help` prints it. default: the value the program starts from, as
    printed ("0.001", "hybrid", "TRUE"); current: its value in that run (the options given);
    description: the rest of the line. An array option has default None: PETSc 3.18 prints only
    the first value of one that is not set (-hc_gravity <0.>), and a string array's placeholder
    (-hc_effects <string1,string2,...>), so -help does not tell its default."""
    name: str
    default: object
    current: str
    description: str


# "  -hc_dt <0.001 : 0.001>: ...", "  -hc_nx <now 32 : formerly 32>: ...", "  -hc_view: <FALSE : FALSE> ...",
# "  -hc_gravity <0.>: ..."; the generic PETSc list at the top is indented by one space and left out
HELP_LINE = re.compile(r"^ {2,}-(?P<name>[A-Za-z][A-Za-z0-9_]*)(?P<flag>:?) <(?P<inside>[^<>]*)>:? ?(?P<description>.*)$")


def parse_help(text):
    """{name: HelpOption} of every option with a value in `hycloth -help` output (the first line
    of each name). Which side is the default depends on the kind, as PETSc 3.18 prints them:
    ints, enums and strings "<now CURRENT : formerly DEFAULT>", reals "<CURRENT : DEFAULT>",
    booleans "-name: <DEFAULT : CURRENT>". A string option's "formerly" is the value it was read
    into, which the library starts at its default: so it is the default only when the run did not
    set it (option_defaults sets nothing but -hc_steps)."""
    options = {}
    for line in text.splitlines():
        m = HELP_LINE.match(line)
        if not m or m["name"] in options:
            continue
        inside, description = m["inside"], m["description"]
        now = re.fullmatch(r"now (.*) : formerly (.*)", inside)
        pair = re.fullmatch(r"(.*) : (.*)", inside)
        if now:
            default, current = now[2], now[1]
        elif pair and m["flag"]:
            default, current = pair[1], pair[2]
        elif pair:
            default, current = pair[2], pair[1]
        else:
            default, current = None, inside
        options[m["name"]] = HelpOption(m["name"], default, current, description)
    return options


@functools.lru_cache(maxsize=None)
def _help(exe, args):
    with tempfile.TemporaryDirectory(prefix="hycloth-help-") as work:
        # one step: -help also runs the scene; -hc_steps is an int, so its default still shows
        result = run(["-help", "-hc_steps", "1", *args], ranks=None, cwd=work, exe=exe, check=True)
    return parse_help(result.stdout)


def help_options(args=(), exe=None):
    """{name: HelpOption} from `hycloth -help -hc_steps 1 args`, run once (per executable and
    args) in a scratch directory. An effect's options are printed only when the scene names it
    (args=["-hc_effects", "wind"]); do not pass a string option you want the default of."""
    return _help(str(executable(exe)), tuple(str(a) for a in args))


def option_defaults(args=(), exe=None):
    """{name: default text} of every option `hycloth -help` prints (see help_options), e.g.
    {"hc_dt": "0.001", "hc_integrator": "hybrid", "hc_monitor": "FALSE", ...}; None for an array
    option, whose default -help does not show (HelpOption)."""
    return {name: option.default for name, option in help_options(args, exe).items()}


def run_scene(scene, steps, output, options=(), ranks=1, timeout=None):
    """Runs meshes/<scene>.yaml for `steps` steps into `output`, which gets the last step's frame
    and every step's /stats; no progress line; raises RunError on failure. The benchmarks' run."""
    args = ["-options_file_yaml", REPO / "meshes" / f"{scene}.yaml", "-hc_steps", steps, "-hc_output_every", steps,
            "-hc_progress", "false", *options]
    Path(output).unlink(missing_ok=True)
    return run(args, ranks, timeout=timeout, check=True, output=output)
