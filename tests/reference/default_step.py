"""Cases on the default step (Newton iterated where the paper's step gains energy, issue 16), where
the work done on the cloth (wind, moving pins: src/integrators/work.c) decides whether a step is
kept or iterated, so a change in how that work is counted changes the trajectory. Stored from the
code at a19c77d (the default step before -hc_adapt_tol's substeps; the build after it agrees to the
last bit on 1 rank and to 2e-13 on 2) in default_step.npz:
`build/venv/bin/python tests/reference/default_step.py`."""
import tempfile
from pathlib import Path

import numpy as np

try:
    from .make_reference import run_case
    from .cases import MESHES
except ImportError:  # run as a script
    from make_reference import run_case
    from cases import MESHES

H30 = 1 / 30
WIND = ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", H30, "-hc_effects", "gravity,wind", "-hc_pins", "left", "-hc_wind_velocity", "0,20,0",
        "-hc_wind_coefficient", 2, "-hc_wind_gust_amplitude", 1, "-hc_wind_gust_frequency", 2]
PINS = ["-hc_nx", 10, "-hc_ny", 10, "-hc_dt", 1e-2, "-hc_pin_velocity", "10,0,5"]


def cases():
    """name -> (ranks, arguments without output options); defaults otherwise"""
    out = {}
    for integ in ("implicit", "hybrid"):
        out[f"wind_h30-{integ}"] = (1, WIND + ["-hc_integrator", integ])
        out[f"pins_h100-{integ}"] = (1, PINS + ["-hc_integrator", integ])
    out["wind_h30-hybrid-2ranks"] = (2, WIND + ["-hc_integrator", "hybrid"])
    out["flag"] = (1, ["-options_file_yaml", str(MESHES / "flag.yaml")])
    out["sphere_drape"] = (1, ["-options_file_yaml", str(MESHES / "sphere_drape.yaml")])
    return {name: (ranks, [str(a) for a in args]) for name, (ranks, args) in out.items()}


def main():
    data = {}
    for name, (ranks, args) in cases().items():
        with tempfile.TemporaryDirectory() as tmp:
            x, v = run_case(ranks, args, tmp)
        data[f"{name}:x"], data[f"{name}:v"] = x, v
        print(f"{name}: {x.shape[0]} particles")
    np.savez_compressed(Path(__file__).resolve().parent / "default_step.npz", **data)


if __name__ == "__main__":
    main()
