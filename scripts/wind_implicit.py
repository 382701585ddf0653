"""What the wind's implicit velocity Jacobian (-hc_wind_implicit) buys at large steps: the flag
scene at growing time steps and two wind strengths, with the wind explicit and implicit, side by
side in one run (a benchmark, not a test). Writes docs/wind_implicit.md."""
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
from hycloth import runs

REPO = Path(__file__).resolve().parent.parent


def run(work, dt, coefficient, implicit):
    out = work / "flag.h5"
    steps = int(round(2.0 / dt))  # 2 s of flapping
    args = ["-options_file_yaml", REPO / "meshes" / "flag.yaml", "-hc_dt", dt, "-hc_steps", steps,
            "-hc_output_every", max(1, steps // 25), "-hc_output", out, "-hc_wind_coefficient", coefficient,
            "-hc_wind_implicit", "true" if implicit else "false", "-hc_ksp_fail", "warn", "-hc_integrator", "implicit"]
    proc = runs.run(args, ranks=None, cwd=work, timeout=None)
    with h5py.File(out, "r") as f:
        s = f["stats"][:]
        done = len(s)
        speed = max(np.abs(f["steps"][k]["velocity"][:]).max() for k in f["steps"])
    failed = proc.returncode != 0
    return {"steps": steps, "done": done, "stable": not failed and done == steps and np.isfinite(speed) and speed < 100,
            "speed": speed, "its": s["ksp_iterations"].mean() if done else float("nan"), "warnings": proc.stdout.count("WARNING: step")}


def main():
    lines = [f"# The wind's implicit Jacobian at large steps\n\nMade by `scripts/wind_implicit{' ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else ''}`: "
             "do not edit by hand. The flag scene (`meshes/flag.yaml`) with every spring implicit (`-hc_integrator implicit`), "
             "2 s of gusting wind, at growing steps and two wind coefficients, the wind's force explicit (its Jacobian left out) "
             "or implicit (`-hc_wind_implicit`). Stable: the run finished with finite velocities below 100 m/s. "
             "Steps done: the steps in the file (written every 1/25 of the run), so a run that blew up shows how far it got. KSP warnings: steps whose solve did not converge (`-hc_ksp_fail warn`).\n",
             "| wind coefficient | dt (s) | wind | stable | steps done | max speed (m/s) | KSP its | KSP warnings |", "|---|---|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp:
        for coefficient in (1.5, 50):
            for dt in (1e-3, 4e-3, 1.6e-2, 4e-2):
                for implicit in (False, True):
                    r = run(Path(tmp), dt, coefficient, implicit)
                    lines.append(f"| {coefficient} | {dt:g} | {'implicit' if implicit else 'explicit'} | {'yes' if r['stable'] else 'no'} | "
                                 f"{r['done']}/{r['steps']} | {r['speed']:.3g} | {r['its']:.1f} | {r['warnings']} |")
                    print(lines[-1], flush=True)
    (REPO / "docs" / "wind_implicit.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
