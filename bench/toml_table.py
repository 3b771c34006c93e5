"""Reading one table of a small TOML settings file (gate rules, tuning objectives)."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from bench.io import InputError, read_text


def read_table(path: str | Path, table: str, error: type[Exception], what: str,
               expected: str = "") -> tuple[Path, dict[str, Any], dict[str, Any]]:
    """(path, whole document, its non-empty ``[table]``) of the TOML file at ``path``, or
    ``error`` with a one-line message naming the file (unreadable, not TOML, table missing)."""

    p = Path(path)
    try:
        doc = tomllib.loads(read_text(p, f"{what} TOML file"))
    except InputError as e:
        raise error(str(e)) from None
    except tomllib.TOMLDecodeError as e:
        raise error(f"{p}: not valid TOML ({e})") from e
    content = doc.get(table)
    if not isinstance(content, dict) or not content:
        raise error(f"{p}: expected a non-empty [{table}] table{expected}")
    return p, doc, content
