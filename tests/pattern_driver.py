"""Steps one cloth per -hc_system_pattern given on the command line, side by side, and records per
step whether its matrix is a new one (a new pattern, so a new preallocation) and the implicit
particles; at the end the positions. Run by tests/test_pattern.py under
build/venv/bin/python tests/pattern_driver.py OUT.pickle STEPS JSON-OPTIONS PATTERN..."""
import json
import pickle
import sys

from hycloth import Cloth


def main():
    out, steps, options, patterns = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3]), sys.argv[4:]
    result = {}
    for pattern in patterns:
        new, implicit, held = [], [], None
        with Cloth(options={**options, "hc_system_pattern": pattern, "hc_output": "none"}) as cloth:
            for _ in range(steps):
                cloth.step()
                matrix = cloth.matrix
                # `held` keeps the last matrix alive, so a new one cannot take its address
                new.append(matrix is not None and matrix is not held)
                held = matrix
                implicit.append(int(cloth.stats()["implicit_particles"]))
            result[pattern] = {"new": new, "implicit": implicit, "x": cloth.get_positions(gather=True).copy()}
    with open(out, "wb") as f:
        pickle.dump(result, f)


if __name__ == "__main__":
    main()
