"""build/venv/bin/python scripts/accuracy_study [flags] (what scripts/accuracy runs), or
python -m accuracy_study [flags] from scripts/: see study.py."""
import sys
from pathlib import Path

if not __package__:
    # run as a path: the directory itself is on sys.path, not scripts/, which holds the package
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from accuracy_study.study import main  # noqa: E402

main()
