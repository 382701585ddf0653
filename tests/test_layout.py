"""The shape of src/ that docs/method.md ("Where things live") describes, checked on the code:
the integrator's type is chosen only inside src/integrators/, the Cloth struct stays small, no two
files call each other, the folders include each other without a cycle, every -hc_ option is read
through the helpers of src/options.c, and the C is formatted with the project's .clang-format."""
import re
import shutil
import subprocess
from collections import defaultdict
from pathlib import Path

import pytest

from conftest import REPO

SRC = REPO / "src"
C_FILES = sorted(p for p in SRC.rglob("*.c"))
H_FILES = sorted(p for p in SRC.rglob("*.h"))


def text(path):
    """The file without comments and string literals, which may name anything"""
    t = path.read_text()
    t = re.sub(r"/\*.*?\*/", " ", t, flags=re.S)
    t = re.sub(r'"(?:\\.|[^"\\])*"', '""', t)
    return t


def folder(path):
    rel = path.relative_to(SRC)
    return rel.parts[0] if len(rel.parts) > 1 else "."


def test_no_integrator_branch_outside_the_integrators():
    offenders = []
    for p in C_FILES + H_FILES:
        if folder(p) == "integrators":
            continue
        for n, line in enumerate(text(p).splitlines(), 1):
            if re.search(r"integrator\s*[!=]=|type_name\s*,\s*CLOTH[A-Z]+|PetscObjectTypeCompare\(\(PetscObject\)cloth", line):
                offenders.append(f"{p.relative_to(REPO)}:{n}: {line.strip()}")
    assert not offenders, "the integrator's type is tested outside src/integrators/:\n" + "\n".join(offenders)


def cloth_fields():
    body = text(SRC / "clothimpl.h").split("struct _p_Cloth {", 1)[1].split("};", 1)[0]
    fields = []
    for decl in body.split(";"):
        decl = " ".join(decl.split())
        if not decl:
            continue
        if decl.startswith("PETSCHEADER"):
            fields += ["hdr", "ops"]  # the macro declares both
            continue
        # declarators after the type: "PetscInt nlocal, nghost" -> 2
        fields += [d.strip() for d in decl.split(",")]
    return fields


def test_the_cloth_struct_has_at_most_40_fields():
    fields = cloth_fields()
    assert 20 < len(fields) <= 40, f"{len(fields)} fields: {fields}"


def defined_functions(path):
    """Non-static functions defined in a file"""
    names = set()
    for m in re.finditer(r"^(?!static)[A-Za-z_][\w \*]*?\b(Cloth\w+)\s*\([^;{]*\)\s*\{", text(path), re.M):
        names.add(m.group(1))
    return names


def call_graph():
    owner = {}
    for p in C_FILES:
        for name in defined_functions(p):
            owner[name] = p
    calls = defaultdict(set)
    for p in C_FILES:
        body = text(p)
        for name, where in owner.items():
            if where != p and re.search(rf"\b{name}\s*\(", body):
                calls[p].add(where)
    return owner, calls


def test_no_two_files_call_each_other():
    owner, calls = call_graph()
    assert len(owner) > 100, "the function definitions were not found"
    pairs = sorted({tuple(sorted((str(a.relative_to(SRC)), str(b.relative_to(SRC))))) for a in calls for b in calls[a] if a in calls.get(b, ())})
    assert not pairs, f"files that call each other: {pairs}"


def test_folders_include_each_other_without_a_cycle():
    edges = defaultdict(set)
    for p in C_FILES + H_FILES:
        for inc in re.findall(r'^#include "([^"]+)"', p.read_text(), re.M):
            target = (p.parent / inc) if (p.parent / inc).exists() else SRC / inc
            assert target.exists(), f"{p.relative_to(REPO)} includes {inc}, which is not in src/"
            a, b = folder(p), folder(target.resolve())
            if a != b and b != ".":  # the root's headers (hycloth.h, clothimpl.h) are everyone's
                edges[a].add(b)
    assert "." not in {b for a in edges for b in edges[a]}
    # depth-first search for a cycle
    state, path = {}, []

    def visit(n):
        state[n] = "open"
        path.append(n)
        for m in sorted(edges[n]):
            if state.get(m) == "open":
                raise AssertionError("include cycle between folders: " + " -> ".join(path[path.index(m):] + [m]))
            if m not in state:
                visit(m)
        path.pop()
        state[n] = "done"

    for n in sorted(edges):
        if n not in state:
            visit(n)
    assert {"integrators", "system", "split", "contact", "model", "parallel", "io", "effects", "cloth"} <= set(edges) | {b for a in edges for b in edges[a]}


def test_every_option_is_read_through_the_helpers():
    offenders = []
    for p in C_FILES:
        if p == SRC / "options.c":
            continue
        for n, line in enumerate(p.read_text().splitlines(), 1):
            if re.search(r'PetscOptions(Real|Int|Bool|EList|String|Enum|RealArray|IntArray|StringArray|ScalarArray)\(\s*("-hc_|opt\b)', line):
                offenders.append(f"{p.relative_to(REPO)}:{n}")
    assert not offenders, "options read around the helpers of src/options.c (their keys would be unknown to scene files): " + ", ".join(offenders)


def test_c_is_formatted():
    exe = shutil.which("clang-format")
    assert exe, "clang-format is missing: scripts/setup installs it"
    files = [str(p) for p in C_FILES + H_FILES] + [str(p) for p in (REPO / "tests").glob("*.c")]
    proc = subprocess.run([exe, "--dry-run", "--Werror", *files], cwd=REPO, capture_output=True, text=True)
    unformatted = sorted({re.sub(r":\d+:\d+:.*", "", line) for line in proc.stderr.splitlines() if "error:" in line})
    assert proc.returncode == 0, f"not formatted as .clang-format says (clang-format -i FILE): {unformatted}"
