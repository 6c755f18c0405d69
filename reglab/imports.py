"""Classes a user names by text: ``FILE.py:CLASS`` or ``MODULE:CLASS``, a controller or a lab of their own.

One loader for both, so that ``--controller`` and a command's ``LAB`` read the same forms and say the
same things when the file is missing, fails to import, or lacks the class.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from reglab.errors import ReglabError, code_location

__all__ = ["import_file", "load_class", "looks_like_class_text", "only_class", "source_file"]

#: The attribute a module imported from a file carries: the file's absolute path.
SOURCE_ATTRIBUTE = "__reglab_source__"


def looks_like_class_text(text: str) -> bool:
    """Whether ``text`` names a class (``FILE.py:CLASS``, ``FILE.py``, ``MODULE:CLASS``) rather than a name."""
    return ":" in text or text.endswith(".py")


def load_class(text: str, what: str, *, reuse: bool = False) -> type:
    """The class named by ``"path/to/file.py:ClassName"`` or ``"package.module:ClassName"``.

    ``what`` ("controller", "lab") names the thing in errors.  With ``reuse``, a file imported before
    (unchanged since) gives the same module, so the same class object.
    """
    where, sep, class_name = text.rpartition(":")
    if not sep or not where or not class_name:
        raise ReglabError(f"a {what} must be given as FILE.py:CLASS or MODULE:CLASS; got {text!r}")
    path = Path(where)
    if where.endswith(".py") or path.exists() or "/" in where:
        module = import_file(path, where, what, reuse=reuse)
        label = f"{what} file {where!r}"
    else:
        try:
            module = importlib.import_module(where)
        except ImportError as exc:
            raise ReglabError(
                f"{what} module {where!r} does not import ({exc}); give FILE.py:CLASS or an importable "
                "MODULE:CLASS such as reglab.controllers:PID"
            ) from None
        label = f"{what} module {where!r}"
    cls = getattr(module, class_name, None)
    if cls is None:
        classes = [n for n, v in vars(module).items() if inspect.isclass(v) and v.__module__ == module.__name__]
        raise ReglabError(f"{label} has no class {class_name!r}; it defines {', '.join(classes) or 'none'}")
    if not inspect.isclass(cls):
        raise ReglabError(f"{class_name!r} in {label} is not a class")
    return cls


def only_class(path_text: str, what: str, test: Any, *, reuse: bool = False) -> str:
    """The name of the one class the file defines for which ``test(cls)`` holds; a ReglabError otherwise."""
    module = import_file(Path(path_text), path_text, what, reuse=reuse)
    classes = [
        name
        for name, value in vars(module).items()
        if inspect.isclass(value) and value.__module__ == module.__name__ and test(value)
    ]
    if len(classes) != 1:
        found = ", ".join(classes) or "none"
        raise ReglabError(
            f"{what} file {path_text!r} defines {len(classes)} {what} classes ({found}); "
            "name the one to use: FILE.py:CLASS"
        )
    return classes[0]


def import_file(path: Path, text: str, what: str, *, reuse: bool = False) -> ModuleType:
    """The module in the Python file ``path`` (``text`` as the user wrote it, for errors)."""
    if not path.is_file():
        raise ReglabError(f"{what} file {text!r} does not exist")
    resolved = path.resolve()
    stat = resolved.stat()
    digest = hashlib.sha1(f"{resolved}|{stat.st_mtime_ns}|{stat.st_size}".encode()).hexdigest()[:16]
    module_name = f"_reglab_{what}_{digest}"
    if reuse and module_name in sys.modules:
        return sys.modules[module_name]
    module_spec = importlib.util.spec_from_file_location(module_name, resolved)
    if module_spec is None or module_spec.loader is None:
        raise ReglabError(f"{what} file {text!r} is not a Python file")
    module = importlib.util.module_from_spec(module_spec)
    setattr(module, SOURCE_ATTRIBUTE, str(resolved))
    sys.modules[module_name] = module
    sys.path.insert(0, str(resolved.parent))
    try:
        module_spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:
        del sys.modules[module_name]
        where = f" (line {exc.lineno})" if isinstance(exc, SyntaxError) else code_location(exc)
        raise ReglabError(f"{what} file {text!r} failed to import: {type(exc).__name__}: {exc}{where}").caused_by(
            exc
        ) from None
    finally:
        sys.path.pop(0)
    return module


def source_file(cls: type) -> str | None:
    """The file another process imports to find ``cls``: the file it was imported from, or the script
    run as ``__main__``; None for a class of an importable module or one made in a notebook."""
    module = sys.modules.get(cls.__module__)
    if module is None:
        return None
    source = getattr(module, SOURCE_ATTRIBUTE, None)
    if source is None and cls.__module__ in ("__main__", "__mp_main__"):
        source = getattr(module, "__file__", None)
        source = str(Path(source).resolve()) if source and source.endswith(".py") else None
    return source
