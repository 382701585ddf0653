"""The main of the Python drivers the tests run under mpiexec (python_driver.py, api_driver.py):

    mpiexec -n R build/venv/bin/python tests/DRIVER.py SPEC.json OUT.pickle [PETSc options]

SPEC.json holds {"scenarios": [[name, {arguments}], ...]}; each scenario runs in order on every
rank (an argument "key" names its result, else its name) and rank 0 pickles {key: result} and
{"ranks": R} into OUT.pickle."""
import json
import pickle
import sys


def drive(scenarios, comm):
    """Runs the spec of sys.argv[1] with the scenario functions `scenarios` (name -> function)"""
    with open(sys.argv[1]) as f:
        spec = json.load(f)
    results = {"ranks": comm.size}
    for name, arguments in spec["scenarios"]:
        key = arguments.pop("key", name)
        results[key] = scenarios[name](**arguments)
    if comm.rank == 0:
        with open(sys.argv[2], "wb") as f:
            pickle.dump(results, f)
