"""One TOML table of a task file, read key by key: every error names the file, the
table, the key, what was expected and what was found; a key no one asked for is
refused with the nearest valid one."""

from __future__ import annotations

import difflib
import fnmatch
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np


class TaskFileError(ValueError):
    """A task file that cannot be used; the message names file, key and value."""


def read_toml(path: Path, content: bytes | None = None, error: type[ValueError] = TaskFileError) -> dict[str, Any]:
    """The TOML file at ``path`` (or ``content``, its bytes) as a dict; ``error`` naming the
    file when it is not UTF-8, not TOML, or holds an integer beyond what Python reads."""
    try:
        if content is None:
            with open(path, "rb") as fh:
                content = fh.read()
        return tomllib.loads(content.decode())
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise error(f"{path}: not UTF-8 text, as a TOML file must be ({err})") from None
    except ValueError as err:  # Python's own limit: an integer of more than 4300 digits
        raise error(f"{path}: a number beyond what Python reads ({err})") from None


class Table:
    """One TOML table whose keys are taken one by one; leftovers are errors."""

    def __init__(self, path: Path, name: str, data: Any, *, required: bool = True):
        if data is None and not required:
            data = {}
        if not isinstance(data, dict):
            raise TaskFileError(
                f"{path}: [{name}]: expected a table, found {data!r}"
                if data is not None
                else f"{path}: missing table [{name}]"
            )
        self.path, self.name, self.data = path, name, dict(data)
        self.asked: list[str] = []  # every key looked for: the valid keys, for "did you mean"

    def error(self, key: str, expected: str, found: Any) -> TaskFileError:
        return TaskFileError(f"{self.path}: [{self.name}] {key}: expected {expected}, found {found!r}")

    def take(self, key: str, kind: type | tuple[type, ...], default: Any = ..., *, expected: str = "") -> Any:
        self.asked.append(key)
        if key not in self.data:
            if default is ...:
                self._refuse_typo([key])  # `grids = 10` is a typo of `grid`, not a missing `grid`
                raise TaskFileError(f"{self.path}: [{self.name}] is missing the key {key!r}")
            return default
        value = self.data.pop(key)
        if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
            raise self.error(key, expected or _kind_name(kind), value)
        if not isinstance(value, kind):
            raise self.error(key, expected or _kind_name(kind), value)
        return value

    def numbers(
        self, key: str, n: int | None, default: Any = ..., *, check=None, expected: str = ""
    ) -> np.ndarray | None:
        """A number (for every dimension) or a list of ``n`` numbers; ``check`` (on the
        array) says which values are allowed, ``expected`` what it allows."""
        value = self.take(key, (int, float, list), default, expected="a number or a list of numbers")
        if value is None:
            return None
        values = value if isinstance(value, list) else [value] * (n or 1)
        if (
            any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values)
            or (n is not None and len(values) != n)
            or not all(finite(v) for v in values)
        ):
            what = f"{n} finite numbers" if n is not None else "finite numbers"
            raise self.error(key, f"a number or a list of {what}", value)
        array = np.asarray(values, dtype=np.float64)
        if check is not None and not np.all(check(array)):
            raise self.error(key, expected, value)
        return array

    def number(self, key: str, default: Any = ..., *, check=None, expected: str = "a number") -> float:
        """One finite number (an integer is one too); ``check`` says which are allowed."""
        value = self.take(key, (int, float), default, expected=expected)
        if not finite(value) or (check is not None and not check(value)):
            raise self.error(key, expected, value)
        return float(value)

    def joint_names(self, key: str, known: list[str], *, required: bool = True) -> list[str]:
        """Joint names from names or fnmatch patterns over ``known``, each pattern's matches in
        model order; left out and not ``required``: none."""
        raw = self.take(key, (str, list), ... if required else [])
        patterns = [raw] if isinstance(raw, str) else raw
        if not patterns and not required:
            return []
        if not patterns:
            raise self.error(key, "at least one joint name or name pattern", raw)
        names: list[str] = []
        for pattern in patterns:
            if not isinstance(pattern, str):
                raise self.error(key, "joint names or name patterns (strings)", raw)
            matched = [n for n in known if fnmatch.fnmatchcase(n, pattern)]
            if not matched:
                raise self.error(key, f"joints of the model (it has {', '.join(known) or 'none'})", pattern)
            names.extend(n for n in matched if n not in names)
        return names

    def finish(self) -> None:
        """Refuse the keys no one asked for, naming the nearest valid key."""
        self._refuse_typo(self.asked)
        if self.data:
            key = next(iter(self.data))
            raise TaskFileError(f"{self.path}: [{self.name}]: unknown key {key!r} (value {self.data[key]!r})")

    def _refuse_typo(self, valid: list[str]) -> None:
        for key, value in self.data.items():
            near = nearest(key, valid)
            if near is not None and key not in valid:
                raise TaskFileError(
                    f"{self.path}: [{self.name}]: unknown key {key!r} (value {value!r}); did you mean {near!r}?"
                )


def nearest(word: str, valid) -> str | None:
    """The valid word closest to a typo'd one, if any is close."""
    found = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.6)
    return found[0] if found else None


def finite(value: int | float) -> bool:
    """Whether a number is finite as a float (a TOML integer may be too large for one)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if set(kinds) == {int, float}:
        return "a number"
    names = {
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "a list",
        dict: "a table",
        bool: "true or false",
    }
    return " or ".join(names.get(k, k.__name__) for k in kinds)
