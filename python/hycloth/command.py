"""The `hycloth` console command of an installed package (pip install): it becomes the C
executable that the wheel keeps in the package, hycloth/bin/hycloth, by exec, so that under
`mpiexec -n 4 hycloth ...` each rank is that program itself (its process, its arguments, its exit
status). The executable is not a script of the wheel because a wheel cannot know where pip puts
scripts relative to site-packages, where the executable finds libhycloth.so (its RPATH is
$ORIGIN/..). Importing this module imports nothing else of the package's but its __init__."""
import os
import sys
from pathlib import Path

import hycloth


def installed_executable():
    """The package's C executable (hycloth/bin/hycloth), or None when the package has none (it
    was not installed by pip, e.g. sources on sys.path). An editable install's package spans
    the sources and build/python/hycloth/, hence the search over __path__."""
    for directory in hycloth.__path__:
        exe = Path(directory) / "bin" / "hycloth"
        if os.access(exe, os.X_OK):
            return exe
    return None


def main():
    """Replaces this process with hycloth/bin/hycloth, given this command's arguments."""
    exe = installed_executable()
    if exe is None:
        sys.exit("hycloth: the package has no executable (hycloth/bin/hycloth): install it with pip "
                 f"(pip install <the repository>); package at {', '.join(hycloth.__path__)}")
    os.execv(exe, [sys.argv[0], *sys.argv[1:]])
