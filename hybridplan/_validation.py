"""Central argument checks: one place that turns bad input into a clear :class:`InvalidInput`."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import InvalidInput


def _describe_shape(shape: Sequence[int | None]) -> str:
    return (
        "("
        + ", ".join("any" if s is None else str(s) for s in shape)
        + (",)" if len(shape) == 1 else ")")
    )


def as_float_array(
    name: str,
    value: object,
    shape: Sequence[int | None] | None = None,
    *,
    finite: bool = True,
    positive: bool = False,
) -> np.ndarray:
    """Return ``value`` as a new read-only float array, or raise :class:`InvalidInput`.

    ``shape`` may contain ``None`` for a free axis. The message names ``name``, the expectation
    and what arrived.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(
            f"{name} must be an array of numbers, got {type(value).__name__}: {exc}"
        ) from None
    # numpy would turn these into floats without a word: text parsed, booleans as 0 and 1,
    # complex numbers stripped of their imaginary part.
    kind = {"U": "text", "S": "text", "b": "booleans", "c": "complex numbers"}.get(raw.dtype.kind)
    if kind is not None:
        raise InvalidInput(f"{name} must be real numbers, got {kind}: {_short(value)}")
    try:
        arr = np.array(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(
            f"{name} must be an array of numbers, got {type(value).__name__}: {exc}"
        ) from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
        if not ok:
            raise InvalidInput(
                f"{name} must have shape {_describe_shape(shape)} but has shape {arr.shape}"
            )
    if arr.ndim == 0:
        if finite and not np.isfinite(arr):
            raise InvalidInput(f"{name} must be finite, got {float(arr)}")
        if positive and arr <= 0:
            raise InvalidInput(f"{name} must be strictly positive, got {float(arr)}")
    if finite and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InvalidInput(
            f"{name} must be finite, but entry {tuple(int(i) for i in bad)} is {arr[tuple(bad)]}"
        )
    if positive and np.any(arr <= 0):
        bad = np.argwhere(arr <= 0)[0]
        raise InvalidInput(
            f"{name} must be strictly positive, but entry {tuple(int(i) for i in bad)} is "
            f"{arr[tuple(bad)]}"
        )
    arr.setflags(write=False)
    return arr


def _short(value: object, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters for a message."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_bool(name: str, value: object) -> bool:
    """``value`` if it is ``True`` or ``False`` (not a truthy string or number), else
    :class:`InvalidInput`."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InvalidInput(f"{name} must be True or False, got {_short(value)}")


def check_int(name: str, value: object, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` within ``[low, high]``, or :class:`InvalidInput` saying which
    range was expected (booleans and integral floats are not integers here)."""
    ok = False
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        number = int(value)
        ok = (low is None or number >= low) and (high is None or number <= high)
    if not ok:
        if low is not None and high is not None:
            what = f"an integer in {low}..{high}"
        elif low is not None:
            what = f"an integer >= {low}"
        else:
            what = "an integer"
        raise InvalidInput(f"{name} must be {what}, got {_short(value)}")
    return number


def check_number(
    name: str,
    value: object,
    low: float | None = None,
    high: float | None = None,
    *,
    above: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a finite ``float`` with ``value >= low`` (``> low`` when ``above``) and
    ``value <= high``, or :class:`InvalidInput` (booleans, text and NaN are refused)."""
    number = math.nan
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    ):
        number = float(value)
    ok = math.isfinite(number)
    if ok and low is not None:
        ok = number > low if above else number >= low
    if ok and high is not None:
        ok = number <= high
    if not ok:
        parts = []
        if low is not None:
            parts.append(f"{'>' if above else '>='} {low:g}")
        if high is not None:
            parts.append(f"<= {high:g}")
        what = "a finite number" + (f" {' and '.join(parts)}" if parts else "")
        what += f" ({unit})" if unit else ""
        raise InvalidInput(f"{name} must be {what}, got {_short(value)}")
    return number


def check_choice(name: str, value: object, choices: Sequence[str]) -> str:
    """``value`` if it is one of the strings ``choices``, else :class:`InvalidInput`."""
    if isinstance(value, str) and value in choices:
        return value
    options = ", ".join(repr(c) for c in choices)
    raise InvalidInput(f"{name} must be one of {options}, got {_short(value)}")


def check_callable(name: str, value: object) -> None:
    """:class:`InvalidInput` unless ``value`` is ``None`` or callable."""
    if value is not None and not callable(value):
        raise InvalidInput(
            f"{name} must be a callable (or None), got {type(value).__name__}: {_short(value)}"
        )


def per_joint(name: str, value: object, dof: int | None, *, positive: bool = True) -> np.ndarray:
    """A per-joint vector ``(dof,)``; a scalar is broadcast only when ``dof`` is known."""
    arr = as_float_array(name, value, finite=False)
    if arr.ndim == 0 and dof is not None:
        arr = np.full(dof, float(arr))
    return as_float_array(name, arr, (dof,), positive=positive)


# Rigid transforms: obstacle poses and link box placements.
_ROTATION_TOL = 1e-9


def as_rotation(name: str, value: object) -> np.ndarray:
    """A proper rotation ``(3, 3)`` (orthonormal, det +1 to 1e-9); ``None`` means identity."""
    if value is None:
        rot = np.eye(3)
        rot.setflags(write=False)
        return rot
    rot = as_float_array(name, value, (3, 3))
    err = float(np.max(np.abs(rot.T @ rot - np.eye(3))))
    if err > _ROTATION_TOL:
        raise InvalidInput(
            f"{name} must be orthonormal (R.T @ R == I to {_ROTATION_TOL:g}), but its largest "
            f"deviation is {err:.3g}"
        )
    det = float(np.linalg.det(rot))
    if abs(det - 1.0) > _ROTATION_TOL:
        raise InvalidInput(
            f"{name} must be a proper rotation with determinant +1, got determinant {det:.6g} "
            "(a reflection)"
        )
    return rot


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """The ``(4, 4)`` rigid transform of a rotation ``(3, 3)`` and a translation ``(3,)``."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def as_transform(name: str, value: object) -> np.ndarray:
    """A homogeneous rigid transform ``(4, 4)`` with a proper rotation block."""
    arr = as_float_array(name, value, (4, 4))
    if not np.array_equal(arr[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidInput(f"{name} must have last row [0, 0, 0, 1], got {arr[3].tolist()}")
    as_rotation(f"{name} rotation block", arr[:3, :3])
    return arr
