"""What the optional compiled build (mypyc) must leave as it is in Python."""

from __future__ import annotations

from typing import TypeVar

T = TypeVar("T")


def python_class(cls: T) -> T:
    """Keep ``cls`` an ordinary Python class in the compiled build; in Python, nothing changes.

    mypyc compiles a class under a decorator it does not know into a regular Python class rather than a native one,
    and that is what the parameter and scenario dataclasses need: they go by pickle to campaign workers (a frozen
    native dataclass cannot be unpickled: mypyc/mypyc#1213), through ``dataclasses.replace`` and through the
    parameter table's walk of their fields and type hints. Compiled code reads their attributes as it reads any
    Python object's."""
    return cls
