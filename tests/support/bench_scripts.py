"""Import a script of ``bench/`` (a folder of scripts, not a package) by its file name."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCH = Path(__file__).resolve().parents[2] / "bench"


def load_bench_script(filename: str) -> ModuleType:
    """The module of ``bench/<filename>``, registered as ``bench_<stem>_under_test``."""
    name = f"bench_{Path(filename).stem}_under_test"
    spec = importlib.util.spec_from_file_location(name, BENCH / filename)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while building a class
    spec.loader.exec_module(module)
    return module
