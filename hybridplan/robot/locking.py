"""Locked joints: a URDF's gripper fingers (or any joint) fixed at a value, mimic joints following.

Pinocchio reduces a model with joints fixed at a reference configuration
(``pinocchio.buildReducedModel``); the frames of the locked joints' links stay, placed at the
locked values. A ``<mimic>`` joint (the Panda's second finger follows its first) is a joint of
its own in Pinocchio's model: it is locked at ``multiplier * value + offset`` when the joint it
follows is locked, and refused when that joint stays free (a trajectory would move it on its own).
Pinocchio's model keeps no mimic tags, so they are read from the URDF's XML here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput


@dataclass(frozen=True)
class Mimic:
    """A URDF ``<mimic>`` tag: this joint's value is ``multiplier * q[joint] + offset``."""

    joint: str
    multiplier: float
    offset: float


def _urdf_root(path: str | PathLike[str]) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InvalidInput(f"could not read URDF {str(path)!r}: {exc}") from None


def mimic_joints(path: str | PathLike[str]) -> dict[str, Mimic]:
    """The ``<mimic>`` tags of the URDF ``path``: mimicking joint name -> :class:`Mimic`."""
    out = {}
    for joint in _urdf_root(path).iter("joint"):
        tag = joint.find("mimic")
        if tag is None:
            continue
        out[str(joint.get("name"))] = Mimic(
            str(tag.get("joint")),
            float(tag.get("multiplier", 1.0)),
            float(tag.get("offset", 0.0)),
        )
    return out


def joint_types(path: str | PathLike[str]) -> dict[str, str]:
    """Each joint's URDF ``type`` (``revolute``, ``continuous``, ``prismatic``, ``fixed``, ...)
    by name: which lock values are angles and which are lengths, before the model is built."""
    return {str(j.get("name")): str(j.get("type")) for j in _urdf_root(path).iter("joint")}


def locked_model(
    model: pin.Model, lock: Mapping[str, float], mimics: Mapping[str, Mimic], where: str
) -> pin.Model:
    """``model`` with the joints of ``lock`` (name -> value, rad or m) fixed, and every mimic
    joint of a locked joint fixed where it follows. ``where`` (the URDF) names the file in
    errors: an unknown joint name, a value outside a joint's limits, a mimic joint whose leader
    stays free."""
    if not isinstance(lock, Mapping):
        raise InvalidInput(f"lock must map joint names to values, got {type(lock).__name__}")
    names = [str(n) for n in model.names[1:]]
    values: dict[str, float] = {}
    for name, value in lock.items():
        if name not in names:
            raise InvalidInput(
                f"{where}: lock names joint {name!r}, which it has not; its joints: {names}"
            )
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise InvalidInput(
                f"{where}: lock[{name!r}] must be a finite number (rad or m), got {value!r}"
            )
        values[name] = float(value)
    for name, mimic in mimics.items():
        if name in values or name not in names:
            continue
        if mimic.joint in values:
            values[name] = mimic.multiplier * values[mimic.joint] + mimic.offset
        else:
            raise InvalidInput(
                f"{where}: joint {name!r} mimics {mimic.joint!r}, which is not locked; lock "
                f"{mimic.joint!r} (lock={{{mimic.joint!r}: value}}) and {name!r} follows it "
                "(a mimic joint cannot move on its own in a plan)"
            )
    if not values:
        return model
    reference = pin.neutral(model)
    ids = []
    for name, value in values.items():
        jid = model.getJointId(name)
        joint = model.joints[jid]
        start = joint.idx_q
        if joint.nq == 2:  # a continuous joint: cos and sin of its angle
            reference[start : start + 2] = math.cos(value), math.sin(value)
        else:
            low, high = model.lowerPositionLimit[start], model.upperPositionLimit[start]
            if not low - 1e-12 <= value <= high + 1e-12:
                raise InvalidInput(
                    f"{where}: joint {name!r} is locked at {value:g}, outside its limits "
                    f"[{low:g}, {high:g}]"
                )
            reference[start] = value
        ids.append(jid)
    return pin.buildReducedModel(model, sorted(ids), np.asarray(reference))
