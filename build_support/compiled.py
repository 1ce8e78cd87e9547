"""The optional compiled build: which modules mypyc turns into C extensions, and how.

The same source, compiled: mypyc translates each listed module's typed Python into C, so a flight runs the
same operations on the same IEEE doubles in the same order and gives the same bits
(``tests/unit/test_compiled_build.py`` flies the golden flights on a compiled tree). The modules are those a
control step runs through (flight controller, its tasks and laws, the plant and sensors); the simulator-link
codec stays Python: compiled, it was no faster, its time being ``struct``'s own (docs/benchmarks.md §1.1).

    ASMC_SITL_MYPYC=1 pip install .                 # a compiled wheel (not with -e: see docs/benchmarks.md)
    python -m build_support.compiled DIR            # a compiled copy of the packages and tests in DIR
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

ENV = "ASMC_SITL_MYPYC"  # "1": setup.py compiles COMPILED
MYPY = "mypy==2.4.1"  # the compiler (mypyc ships with mypy); the version the type check pins
ROOT = Path(__file__).resolve().parents[1]

COMPILED = (
    "autopilot/battery.py",
    "autopilot/checks.py",
    "autopilot/commander.py",
    "autopilot/common/airframe.py",
    "autopilot/common/fence.py",
    "autopilot/common/geo.py",
    "autopilot/common/linalg3.py",
    "autopilot/common/mixer.py",
    "autopilot/common/rotations.py",
    "autopilot/control/allocation.py",
    "autopilot/control/asmc.py",
    "autopilot/control/attitude_sticks.py",
    "autopilot/control/envelope.py",
    "autopilot/control/follow.py",
    "autopilot/control/guidance.py",
    "autopilot/control/orbit.py",
    "autopilot/control/pd.py",
    "autopilot/control/position.py",
    "autopilot/control/reference.py",
    "autopilot/control/sticks.py",
    "autopilot/estimation/estimator.py",
    "autopilot/failsafe.py",
    "autopilot/flight_controller.py",
    "autopilot/geofence.py",
    "autopilot/health.py",
    "autopilot/land_detector.py",
    "autopilot/manual_signal.py",
    "autopilot/modes/attitude.py",
    "autopilot/modes/base.py",
    "autopilot/modes/descent.py",
    "autopilot/modes/follow_target.py",
    "autopilot/modes/hold.py",
    "autopilot/modes/land.py",
    "autopilot/modes/manual.py",
    "autopilot/modes/mission.py",
    "autopilot/modes/offboard.py",
    "autopilot/modes/orbit.py",
    "autopilot/modes/registry.py",
    "autopilot/modes/rtl.py",
    "autopilot/modes/takeoff.py",
    "sim/aero.py",
    "sim/disturbances.py",
    "sim/failures.py",
    "sim/flightlog.py",
    "sim/noise.py",
    "sim/plant.py",
    "sim/runner.py",
    "sim/sensors.py",
    "sim/simulation.py",
    "sim/wind.py",
)

# Never fuse a*b + c into one FMA (GCC does where the target has it, e.g. under -march=native): the compiled
# floats must round as CPython's do.
C_FLAGS = ("-ffp-contract=off",)


def extensions() -> list[Any]:
    """setuptools Extensions for COMPILED, paths relative to the project root (the current directory)."""
    from mypyc.build import mypycify

    exts = mypycify(list(COMPILED), opt_level="3")
    for ext in exts:
        ext.extra_compile_args = [*ext.extra_compile_args, *C_FLAGS]
    return exts


def build_tree(dest: Path, source: Path = ROOT) -> Path:
    """A copy of the packages and tests in ``dest`` with COMPILED built in place beside their sources.

    A copy, so that the source tree never holds an extension that would shadow an edited ``.py``."""
    ignore = shutil.ignore_patterns("__pycache__", "*.so", "*.pyc")
    for name in ("autopilot", "sim", "gcs", "tests", "build_support"):
        shutil.copytree(source / name, dest / name, ignore=ignore, dirs_exist_ok=True)
    r = subprocess.run(
        [sys.executable, "-c", "from build_support.compiled import _build_in_place; _build_in_place()"],
        cwd=dest,
        env={**os.environ, "PYTHONPATH": str(dest)},
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:  # mypyc's own messages say what it refused, e.g. a type error in a listed module
        raise RuntimeError(f"the compiled build failed:\n{r.stdout[-4000:]}{r.stderr[-4000:]}")
    return dest


def _build_in_place() -> None:
    from setuptools import setup

    setup(name="asmc-sitl-compiled", ext_modules=extensions(), script_args=["build_ext", "--inplace"])


def main() -> None:
    ap = argparse.ArgumentParser(description="Build a compiled copy of the packages and tests (mypyc).")
    ap.add_argument("dest", type=Path, help="directory for the copy (created; an existing copy is updated)")
    dest = ap.parse_args().dest.resolve()
    dest.mkdir(parents=True, exist_ok=True)
    build_tree(dest)
    print(dest)


if __name__ == "__main__":
    main()
