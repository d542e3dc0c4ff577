"""Writing files: atomically (a temporary file, then a rename) and JSON in a compact layout."""

from __future__ import annotations

import json
import os
import re
import tempfile
from typing import Any, Callable


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str, write: Callable[[Any], None], binary: bool = False) -> None:
    """Call ``write(file)`` on a temporary file next to ``path``, then rename.

    The temporary file is fsynced and moved over ``path`` with
    ``os.replace``; on any error it is removed and ``path`` is untouched.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=folder)
    try:
        os.chmod(tmp, 0o666 & ~_current_umask())  # mkstemp creates 0600
        opened = os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="")
        with opened as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


_JSON_SCALAR = r'"[^"\\\n]*"|-?[0-9.eE+-]+|null|true|false'
_JSON_FLAT_LIST = re.compile(rf"\[\s*(?:{_JSON_SCALAR})(?:,\s*(?:{_JSON_SCALAR}))*\s*\]")


def dumps_json(document: Any) -> str:
    """Strict JSON (no NaN), indented, each list of plain values on one line."""
    text = json.dumps(document, indent=2, allow_nan=False)
    return (
        _JSON_FLAT_LIST.sub(
            lambda m: "[" + ", ".join(re.findall(_JSON_SCALAR, m.group(0))) + "]", text
        )
        + "\n"
    )
