"""The optional compiled build (build_support/compiled.py); the package's metadata is in pyproject.toml."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from setuptools import setup

from build_support.compiled import ENV, extensions

setup(ext_modules=extensions() if os.environ.get(ENV) == "1" else [])
