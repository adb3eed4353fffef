"""An SRDF's disabled collision pairs: link pairs the self-collision check leaves out.

MoveIt's Setup Assistant writes ``<disable_collisions link1=... link2=... reason=.../>`` for the
link pairs that are adjacent, always in contact or never in contact. Pinocchio applies them to
its own collision pairs (``pinocchio.removeCollisionPairs``), but the self-collision check here
pairs link boxes, not Pinocchio's geometry objects, so the tags are read from the XML: one
element type with two attributes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable
from os import PathLike

from ..errors import InvalidInput


def disabled_pairs(path: str | PathLike[str], links: Iterable[str]) -> frozenset[frozenset[str]]:
    """The link pairs ``{link1, link2}`` that the SRDF ``path`` disables, each a link of the
    robot (``links``: its link names), or :class:`InvalidInput` naming the file and the link."""
    known = set(links)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InvalidInput(f"could not read SRDF {str(path)!r}: {exc}") from None
    out = set()
    for tag in root.iter("disable_collisions"):
        pair = (tag.get("link1"), tag.get("link2"))
        for link in pair:
            if link not in known:
                raise InvalidInput(
                    f"SRDF {str(path)!r} disables a pair with link {link!r}, which the robot "
                    f"has not; its links: {sorted(known)}"
                )
        out.add(frozenset(str(link) for link in pair))
    return frozenset(out)
