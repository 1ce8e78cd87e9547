"""The shape the flight modes keep (docs/architecture.md §7): every mode is one task in its own module under
autopilot/modes/ with one registry row; a task module imports neither the commander, the flight controller, the
failsafe nor another task module, and reads nothing of the commander's state; the commander stays small."""

import ast
import inspect
from pathlib import Path

import autopilot
from autopilot.common.modes import Mode
from autopilot.modes.base import Task
from autopilot.modes.registry import MODES

ROOT = Path(autopilot.__file__).parent
TASK_MODULES = {spec.task.__module__ for spec in MODES.values()}
FORBIDDEN = {"autopilot.commander", "autopilot.flight_controller", "autopilot.failsafe", "autopilot.mavlink"}


def _imports(module: str) -> set[str]:
    tree = ast.parse(Path(inspect.getfile(__import__(module, fromlist=["_"]))).read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_every_mode_has_one_registry_row_with_a_task_in_the_modes_folder():
    assert list(MODES) == list(Mode)  # one row each, in the order AVAILABLE_MODES numbers them
    for mode, spec in MODES.items():
        assert issubclass(spec.task, Task) and spec.task.__module__.startswith("autopilot.modes."), mode
        assert spec.task.update is not Task.update, f"{spec.task.__name__} flies nothing"


def test_no_task_module_imports_the_commander_or_another_task():
    for module in TASK_MODULES:
        imported = _imports(module)
        assert not {i for i in imported for f in FORBIDDEN if i == f or i.startswith(f + ".")}, module
        others = (TASK_MODULES - {module}) & imported
        assert not others, f"{module} imports the task module(s) {others}"


def test_no_task_reads_the_commanders_state():
    """A task sees the vehicle through its TaskInput and its own attributes only: no name ``commander`` or ``fc``
    in a task module, and ``.commander`` only as the configuration's parameter group (``self.config().commander``,
    ``cfg.commander``)."""

    def on_config(n: ast.Attribute) -> bool:
        return isinstance(n.value, ast.Call) or (isinstance(n.value, ast.Name) and n.value.id == "cfg")

    for module in TASK_MODULES | {"autopilot.modes.descent"}:
        tree = ast.parse(Path(inspect.getfile(__import__(module, fromlist=["_"]))).read_text())
        names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        attrs = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and not on_config(n)}
        assert not ({"commander", "fc"} & (names | attrs)), module


def _long_functions(path: Path, limit: int = 80) -> list[str]:
    tree = ast.parse(path.read_text())
    return [
        f"{path.name}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)"
        for n in ast.walk(tree)
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and n.end_lineno - n.lineno + 1 > limit
    ]


def test_the_commander_stays_small_and_no_function_grows_past_80_lines():
    assert len((ROOT / "commander.py").read_text().splitlines()) <= 300
    files = [*(ROOT / "modes").glob("*.py"), *(ROOT / n for n in ("commander.py", "failsafe.py", "checks.py"))]
    files.append(ROOT / "flight_controller.py")
    assert [f for p in files for f in _long_functions(p)] == []
