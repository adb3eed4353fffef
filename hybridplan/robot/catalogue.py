"""The arms of ``example-robot-data``, by name: URDF, meshes, SRDF and locked grippers resolved.

``example-robot-data`` installs its robots in a data folder of the Python environment
(``<site-packages>/cmeel.prefix/share/example-robot-data/robots``), not as an importable
module; :func:`example_robot_data` finds that folder from the installed distribution, and every
``package://example-robot-data/...`` mesh URI resolves against its parent.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import cast

from ..errors import InvalidInput
from .model import Robot


@dataclass(frozen=True)
class CatalogueEntry:
    """One arm: its URDF and SRDF under ``example-robot-data/robots``, and the joints locked by
    default (a gripper's, value in rad or m)."""

    urdf: str
    srdf: str | None
    lock: Mapping[str, float] = field(default_factory=dict)


ARMS: dict[str, CatalogueEntry] = {
    "panda": CatalogueEntry(
        "panda_description/urdf/panda.urdf",
        "panda_description/srdf/panda.srdf",
        {"panda_finger_joint1": 0.0},  # the second finger mimics the first
    ),
    "ur3": CatalogueEntry("ur_description/urdf/ur3_robot.urdf", None),
    "ur5": CatalogueEntry("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur10": CatalogueEntry("ur_description/urdf/ur10_robot.urdf", None),
    "xarm7": CatalogueEntry("xarm_description/urdf/xarm7.urdf", "xarm_description/srdf/xarm7.srdf"),
    "kinova": CatalogueEntry(
        "kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf"
    ),
    "z1": CatalogueEntry(
        "z1_description/urdf/z1.urdf", "z1_description/srdf/z1.srdf", {"jointGripper": 0.0}
    ),
}


def example_robot_data() -> Path:
    """The folder that holds ``example-robot-data`` (the ``package_dirs`` entry its mesh URIs
    need), or :class:`InvalidInput` saying how to install it."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise InvalidInput(
            "the catalogue's arms come from the 'example-robot-data' package: "
            "pip install 'hybridplan[robots]' (or example-robot-data)"
        ) from None
    # An installed distribution locates files as pathlib paths; typeshed only promises the
    # SimplePath protocol (which os.PathLike is not).
    return Path(cast(PathLike[str], dist.locate_file("cmeel.prefix/share")))


def arm_files(name: str) -> tuple[Path, Path | None]:
    """The URDF and SRDF (``None`` if it has none) of the arm ``name`` of :data:`ARMS`."""
    if name not in ARMS:
        raise InvalidInput(f"unknown arm {name!r}; the catalogue has {sorted(ARMS)}")
    entry = ARMS[name]
    robots = example_robot_data() / "example-robot-data" / "robots"
    return robots / entry.urdf, None if entry.srdf is None else robots / entry.srdf


def example_robot(
    name: str,
    lock: Mapping[str, float] | None = None,
    collision: bool = True,
    geometry: str = "boxes",
) -> Robot:
    """The arm ``name`` of :data:`ARMS` from ``example-robot-data``, carrying the shapes
    enclosing its moving links' collision meshes (unless ``collision`` is false; ``geometry``
    as in :func:`~hybridplan.robot.urdf.urdf_link_boxes`) and its SRDF's disabled pairs.
    ``lock`` adds to (or overrides) the entry's locked joints."""
    urdf, srdf = arm_files(name)
    return Robot.from_urdf(
        urdf,
        [example_robot_data()],
        name=name,
        collision=collision,
        lock={**ARMS[name].lock, **({} if lock is None else dict(lock))},
        srdf=srdf,
        geometry=geometry,
    )


def ur5() -> Robot:
    """Universal Robots' UR5 from ``example-robot-data`` (URDF and collision meshes), carrying
    the boxes enclosing its moving links' collision meshes."""
    return example_robot("ur5")
