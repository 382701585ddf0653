"""A hard initial state set from Python, then the executable's run, for tests/test_stability.py:

    mpiexec -n R build/venv/bin/python tests/stability_driver.py SPEC.json RESULT.json

SPEC.json: {"options": {...}, "state": "random_velocity" | "coincident", "amplitude": A}.
- random_velocity: every free particle gets a velocity, each component in [-A, A] m/s, a
  pseudo-random function of its position (so 1 and 2 ranks start from the same state);
- coincident: every particle but the pins (the grid's top corners, at z = 0 and x = 0 or 1) is
  put at one point, the cloth's centre: every spring between them has length 0.
Then cloth.run() writes -hc_output as the executable does. RESULT.json (rank 0): {"error": the
library's message or null}."""
import json
import sys

import numpy as np

import hycloth


def pseudo_random(x, seed):
    """A value in [-1, 1) per row of x, the same wherever the row is computed."""
    return 2 * np.modf(np.abs(np.sin(x @ np.array([12.9898, 78.233, 37.719]) + seed) * 43758.5453))[0] - 1


def main():
    spec = json.loads(open(sys.argv[1]).read())
    error = None
    cloth = hycloth.Cloth(options=spec["options"])
    try:
        cloth.set_up()
        x = cloth.positions.getArray().reshape(-1, 3)
        pinned = (np.abs(x[:, 2]) < 1e-12) & ((np.abs(x[:, 0]) < 1e-12) | (np.abs(x[:, 0] - 1) < 1e-12))
        if spec["state"] == "random_velocity":
            v = cloth.velocities.getArray().reshape(-1, 3).copy()
            for c in range(3):
                v[:, c] = np.where(pinned, v[:, c], spec["amplitude"] * pseudo_random(x, 1.0 + c))
            cloth.velocities.setArray(v.ravel())
        elif spec["state"] == "coincident":
            x = x.copy()
            x[~pinned] = [0.5, 0.0, -0.5]
            cloth.positions.setArray(x.ravel())
        else:
            raise ValueError(f"unknown state {spec['state']}")
        cloth.run()
    except hycloth.Error as e:
        error = str(e)
    finally:
        cloth.destroy()
    if cloth.comm.getRank() == 0:
        with open(sys.argv[2], "w") as f:
            json.dump({"error": error}, f)


if __name__ == "__main__":
    main()
