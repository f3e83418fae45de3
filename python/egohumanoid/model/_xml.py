"""XML serialisation shared by the MJCF and URDF writers (numbers are printed by :mod:`.canonical`)."""

from __future__ import annotations

import xml.etree.ElementTree as ET


def to_text(root: ET.Element, header_comment: str) -> str:
    """Pretty-printed XML text with a leading comment, ending in a newline."""
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return f"<!-- {header_comment} -->\n{body}\n"
