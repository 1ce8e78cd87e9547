"""The optional compiled build (build_support/compiled.py) is the same program: every module it lists loads as
a C extension, and the unit suite, the golden flights bit for bit among them, passes on it."""

import importlib.machinery
import os
import shutil
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import pytest

from build_support import compiled

ROOT = Path(__file__).resolve().parents[2]

# Tests of things the compiled build does differently by design, each with why (the rest of the suite must pass).
PYTHON_ONLY = {
    # a compiled class cannot be subclassed or deep-copied by Python code (docs/benchmarks.md §1.1)
    "tests/unit/autopilot/mavlink/test_standard_modes.py::"
    "test_the_interface_streams_current_mode_and_the_monitor_once_the_set_changed": "subclasses FlightController",
    "tests/unit/autopilot/test_flight_controller_dt.py": "deep-copies a flying FlightController",
    # source-shape checks read each module's file, which is an extension here
    "tests/unit/autopilot/test_modes_shape.py": "reads the modules' source files",
    "tests/unit/autopilot/test_params_doc.py::test_docs_parameters_md_is_the_generated_reference": "reads docs/",
    __file__.removeprefix(str(ROOT) + "/"): "this test",
}


def _env(tree: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1"}


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    dest = compiled.build_tree(tmp_path_factory.mktemp("compiled"))
    shutil.copy(ROOT / "pyproject.toml", dest)  # the suite's configuration (markers, timeout)
    return dest


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_every_listed_module_is_compiled(tree):
    modules = [p.removesuffix(".py").replace("/", ".") for p in compiled.COMPILED]
    code = "import importlib, sys\nfor m in sys.argv[1:]: print(importlib.import_module(m).__file__)"
    out = subprocess.run(
        [sys.executable, "-c", code, *modules], cwd=tree, env=_env(tree), capture_output=True, text=True, check=True
    ).stdout.split()
    suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    assert [Path(f).is_relative_to(tree) and f.endswith(suffixes) for f in out] == [True] * len(modules), out


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_unit_suite_and_the_golden_flights_pass_on_the_compiled_build(tree):
    deselect = [f"--deselect={t}" for t in PYTHON_ONLY]
    report = tree / "report.xml"
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0", f"--junitxml={report}"]
    r = subprocess.run([*cmd, "tests/unit", *deselect], cwd=tree, env=_env(tree), capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]
    golden = [c for c in ElementTree.parse(report).iter("testcase") if c.get("classname", "").endswith("test_golden")]
    assert len(golden) == 46 and not any(len(c) for c in golden)  # flown, and none failed or skipped
