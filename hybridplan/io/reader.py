"""Checked reads of parsed TOML values: every failure names the file, the key path and what was
expected against what was found.

:mod:`.scenario` reads its sections with a :class:`KeyReader`; nothing here knows what a
scenario is.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import fields
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np

from ..errors import InvalidInput


class ScenarioError(InvalidInput):
    """A scenario file is malformed: the message names the file, the key path and what was
    expected against what was found."""


def describe(value: object) -> str:
    """What a TOML value is, for "found ..." in messages."""
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    return type(value).__name__


def _is_number(value: object) -> TypeGuard[float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class KeyReader:
    """Checked reads of TOML values, each failure a :class:`ScenarioError` that names the file
    and the key path."""

    def __init__(self, source: Path | None):
        self.source = source
        self.label = str(source) if source is not None else "<scenario>"
        self.base = source.parent if source is not None else Path.cwd()

    def error(self, key: str, message: str) -> ScenarioError:
        where = f"{key}: " if key else ""
        return ScenarioError(f"{self.label}: {where}{message}")

    def table(
        self, key: str, value: object, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table, found {describe(value)}")
        for k in value:
            if k not in allowed:
                close = difflib.get_close_matches(k, allowed, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise self.error(
                    join_key(key, k), f"unknown key{hint}; allowed: {', '.join(allowed)}"
                )
        for k in required:
            if k not in value:
                what = "section" if not key else "key"
                # A top-level key written after a [table] header lands in that table.
                inside = [
                    join_key(join_key(key, t), k)
                    for t, sub in value.items()
                    if isinstance(sub, dict) and k in sub
                ]
                hint = (
                    f" (found {inside[0]}: a top-level key must come before the first [table] "
                    "header)"
                    if inside
                    else ""
                )
                raise self.error(join_key(key, k), f"missing required {what}{hint}")
        return value

    def number(self, key: str, value: object, *, positive: bool = False, unit: str = "") -> float:
        what = "a positive number" if positive else "a number"
        what += f" ({unit})" if unit else ""
        if not _is_number(value):
            raise self.error(key, f"expected {what}, found {describe(value)}")
        x = float(value)
        if not math.isfinite(x) or (positive and x <= 0):
            raise self.error(key, f"expected {what}, found {value!r}")
        return x

    def numbers(
        self, key: str, value: object, n: int, what: str, *, positive: bool = False
    ) -> np.ndarray:
        if not isinstance(value, list) or len(value) != n:
            found = f"{len(value)}" if isinstance(value, list) else describe(value)
            raise self.error(key, f"expected {n} numbers {what}, found {found}")
        return np.array(
            [self.number(f"{key}[{i}]", v, positive=positive) for i, v in enumerate(value)]
        )

    def string(self, key: str, value: object) -> str:
        if not isinstance(value, str) or not value:
            raise self.error(key, f"expected a non-empty string, found {describe(value)}")
        return value

    def choice(self, key: str, value: object, choices: tuple[str, ...]) -> str:
        if value not in choices or not isinstance(value, str):
            options = ", ".join(repr(c) for c in choices)
            raise self.error(key, f"expected one of {options}, found {describe(value)}")
        return value

    def like(self, key: str, value: object, default: object) -> object:
        """``value`` checked to have the TOML type of a dataclass field's ``default``."""
        if isinstance(default, bool):
            ok, what = isinstance(value, bool), "true or false"
        elif isinstance(default, int):
            ok, what = isinstance(value, int) and not isinstance(value, bool), "an integer"
        elif isinstance(default, float):
            ok, what = _is_number(value) and math.isfinite(value), "a finite number"
        else:
            ok, what = isinstance(value, str), "a string"
        if not ok:
            raise self.error(key, f"expected {what}, found {describe(value)}")
        return value

    def build(self, key: str, factory: Any, *args: object, **kwargs: object) -> Any:
        """Call a library constructor, re-raising its validation error with the key path."""
        try:
            return factory(*args, **kwargs)
        except InvalidInput as exc:
            raise self.error(key, str(exc)) from exc

    def path(self, key: str, value: object) -> Path:
        p = Path(self.string(key, value))
        return p if p.is_absolute() else self.base / p

    def dataclass_table(self, key: str, value: object, cls: type) -> object:
        defaults = {f.name: f.default for f in fields(cls)}
        t = self.table(key, value, tuple(defaults))
        kwargs = {k: self.like(f"{key}.{k}", v, defaults[k]) for k, v in t.items()}
        return self.build(key, cls, **kwargs)


def join_key(key: str, sub: str) -> str:
    return f"{key}.{sub}" if key else sub
