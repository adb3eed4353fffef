"""Central argument checks: one place that turns bad input into a clear :class:`InvalidInput`."""

from __future__ import annotations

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
        arr = np.array(value, dtype=float)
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
