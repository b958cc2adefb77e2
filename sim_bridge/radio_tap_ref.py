"""How a radio tap factory crosses into the emulator's child process.

`tap_spec(factory)` describes a module-level class or function by module, source file and
qualified name (so one a test or bench loaded from a file path is found again by that path), and
anything else by pickling it; `tap_from_spec(spec)` gets the factory back in the child.
"""

from __future__ import annotations

import sys
from collections.abc import Callable


def import_for_unpickling(module: str | None, file: str | None) -> None:
    """Make `module` importable in this process: by name, or from `file` under that name
    (a module the parent loaded from a path, e.g. a bench module a test loaded by spec)."""
    import importlib
    import importlib.util

    if not module or module in sys.modules:
        return
    try:
        importlib.import_module(module)
    except ImportError:
        if not file:
            raise
        spec = importlib.util.spec_from_file_location(module, file)
        if spec is None or spec.loader is None:
            raise
        mod = importlib.util.module_from_spec(spec)
        sys.modules[module] = mod
        spec.loader.exec_module(mod)


def tap_spec(factory: Callable) -> tuple:
    """How the child finds `factory`: by module, file and qualified name for a module-level
    class or function (also one the parent loaded from a file path), else pickled."""
    import pickle

    module = getattr(factory, "__module__", None)
    qualname = getattr(factory, "__qualname__", "")
    if module and qualname and "<" not in qualname:
        return ("ref", module, source_file(factory, module), qualname)
    return ("pickle", pickle.dumps(factory))


def source_file(obj: object, module: str) -> str | None:
    """The file defining `obj` (also when its module was loaded by path and not registered)."""
    file = getattr(sys.modules.get(module), "__file__", None)
    if file:
        return file
    code = getattr(obj, "__code__", None)
    if code is None:
        functions = (getattr(v, "__code__", None) for v in vars(obj).values())
        code = next((c for c in functions if c is not None), None)
    return code.co_filename if code is not None else None


def tap_from_spec(spec: tuple) -> Callable:
    """The factory `tap_spec` described, found (or unpickled) in this process."""
    import pickle

    if spec[0] == "pickle":
        return pickle.loads(spec[1])
    _, module, file, qualname = spec
    import_for_unpickling(module, file)
    obj = sys.modules[module]
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj
