"""A Cloth's options in PETSc's options database, for as long as the Cloth lives.

The library reads its options from PETSc's one database, and not only at set-up: the matrix is
re-created (and reads -mat_type) whenever the implicit set changes, and unused options are
reported after the first step. So a Cloth's options go in when it is made and come out when it
is destroyed, and any value they replaced is put back; a Cloth never inherits the options of one
destroyed before it. With an options prefix (Cloth(prefix="a_")) they go in under it (-a_hc_nx,
-a_ksp_type) and the library reads them there, so Cloths alive at the same time with different
prefixes never share an option; without one, two Cloths alive at once share the database."""
import os
import re
import sys
import tempfile

from petsc4py import PETSc

from . import _bindings

# the key that names a YAML scene file, as on the command line
SCENE_KEY = "options_file_yaml"


def option_value(value):
    """A Python value as PETSc option text: None for a bare flag, true/false for booleans,
    comma-separated for sequences (-hc_gravity 0,0,-9.81), repr-exact for floats."""
    if value is None:
        return None
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return ",".join(option_value(v) for v in value)
    return str(value)


def option_name(key):
    if not isinstance(key, str) or not key.lstrip("-"):
        raise TypeError(f"option names are strings such as 'hc_nx' or '-ksp_type', not {key!r}")
    return key.lstrip("-")


def check_prefix(prefix):
    """A PETSc options prefix: letters, digits and underscores, not starting with a dash or a digit
    (PETSc's own rule is only 'no leading dash'; the rest keeps -PREFIXhc_nx one readable word)."""
    if prefix is None:
        return None
    if not isinstance(prefix, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix):
        raise ValueError(f"prefix: an options prefix is letters, digits and underscores, such as 'left_', not {prefix!r}")
    return prefix


class ScopedOptions:
    """Puts a dict of options into the database, under `prefix` if one is given (in order: a YAML
    scene file given as 'options_file_yaml' goes in where it stands, so later keys override it, as
    on the command line) and takes them out again with restore()."""

    def __init__(self, options, comm, prefix=None):
        # the values the options replaced, to put back: name -> previous value, or absent
        self._replaced = {}
        self.prefix = check_prefix(prefix)
        self.scenes = []  # the scene files, in order (Cloth.check_scene_keys)
        self._db = PETSc.Options(self.prefix) if self.prefix else PETSc.Options()
        try:
            for key, value in (options or {}).items():
                name = option_name(key)
                if name == SCENE_KEY:
                    for scene_name, scene_value in read_scene(value, comm):
                        self._set(scene_name, scene_value)
                    self.scenes.append(os.fspath(value))
                else:
                    self._set(name, option_value(value))
        except BaseException:
            self.restore()
            raise

    def _set(self, name, text):
        if name not in self._replaced:
            self._replaced[name] = self._db.getString(name) if self._db.hasName(name) else _ABSENT
        self._db.setValue(name, text)

    def restore(self):
        for name, previous in reversed(list(self._replaced.items())):
            if previous is _ABSENT:
                self._db.delValue(name)
            else:
                self._db.setValue(name, previous)
        self._replaced = {}


class _Absent:
    def __repr__(self):
        return "<absent>"


_ABSENT = _Absent()


def read_scene(path, comm):
    """The (name, value) pairs of a YAML scene file, read by PETSc's YAML reader; an error names
    the file."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"options_file_yaml: scene file {path} does not exist")
    ok, why = stderr_of(lambda: _bindings.check_scene_file(path, comm))
    if not ok:
        # rank 0 read the file and has the library's message (file, line, problem)
        raise ValueError(why or f"options_file_yaml: scene file {path} is not valid YAML")
    return _bindings.read_yaml_options(path, comm)


def stderr_of(call):
    """call()'s result and what it printed on the C library's stderr (which Python cannot catch
    otherwise), without the "hycloth: " prefix."""
    with tempfile.TemporaryFile() as captured:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(captured.fileno(), 2)
        try:
            result = call()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        text = captured.read().decode(errors="replace").strip()
    return result, text.removeprefix("hycloth: ")
