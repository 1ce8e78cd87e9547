"""setuptools' PEP 517 backend, asking for the compiler only when the compiled build is wanted."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 (the hooks this module does not change)

from build_support.compiled import ENV, MYPY

Settings = dict[str, Any] | None


def _requires(setuptools_hook: Callable[[Settings], list[str]], config_settings: Settings) -> list[str]:
    if os.environ.get(ENV) != "1":
        return setuptools_hook(config_settings)
    # setuptools would run setup.py to ask, and setup.py imports mypyc, which this answer brings.
    return [MYPY]


def get_requires_for_build_wheel(config_settings: Settings = None) -> list[str]:
    return _requires(_setuptools.get_requires_for_build_wheel, config_settings)


def get_requires_for_build_editable(config_settings: Settings = None) -> list[str]:
    return _requires(_setuptools.get_requires_for_build_editable, config_settings)
