"""Which format a scenario file is in, by its content: TOML, an SSP archive, an SSD beside its
FMUs, or an OSP configuration; and the translation of the foreign ones into scenario data.

The suffix is not trusted: a zip archive is an SSP whatever its name, and an XML file is told by
its root element (``<OspSystemStructure>``, ``<ssd:SystemStructureDescription>``). An XML file that
is neither gets a message saying what its root element is and what was expected.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from orchestration.formats.osp_md import local

TOML, SSP, SSD, OSP = "toml", "ssp", "ssd", "osp"
_ZIP = b"PK\x03\x04"


def sniff(path: Path) -> tuple[str, str]:
    """(format, root element name for an XML file, else "") of a scenario file."""
    try:
        with open(path, "rb") as f:
            head = f.read(512)
    except OSError:
        return TOML, ""      # read_toml reports why it cannot be read
    if head.startswith(_ZIP) or path.suffix.lower() == ".ssp":
        return SSP, ""
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if not text.startswith(b"<"):
        return TOML, ""
    try:
        for _event, el in ET.iterparse(path, events=("start",)):
            name = local(el.tag)
            break
        else:  # pragma: no cover - a document has a root element
            name = ""
    except (ET.ParseError, LookupError, ValueError):   # also an unknown declared encoding
        return "xml", ""
    if name == "OspSystemStructure":
        return OSP, name
    if name == "SystemStructureDescription":
        return SSD, name
    return "xml", name


def load_foreign(path: Path, kind: str, root: str, problems: list[str],
                 stop: float | None = None, notes: list[str] | None = None) -> tuple[dict | None, Path | None]:
    """Scenario data and FMU base folder of a non-TOML scenario file (see :func:`sniff`);
    ``notes`` gets why an OSP configuration has no stop time."""
    if kind == SSP or kind == SSD:
        from orchestration.formats.ssp_read import load_data
        return load_data(path, problems)
    if kind == OSP:
        from orchestration.formats.osp_read import load_data as load_osp
        return load_osp(path, problems, stop=stop, notes=notes)
    if not root:
        try:
            ET.parse(path)
        except (ET.ParseError, LookupError, ValueError) as exc:
            problems.append(f"{path.name}: broken XML ({exc}): expected an OSP configuration (<OspSystemStructure>) "
                            f"or an SSP system structure (<ssd:SystemStructureDescription>)")
            return None, None
    what = f"its root element is <{root}>" if root else "it has no root element"
    hint = ""
    if root == "OspModelDescription":
        hint = " (an OSP model description describes one FMU; give the OspSystemStructure.xml that uses it)"
    elif root == "fmiModelDescription":
        hint = " (an FMU's model description; give the scenario that uses the FMU)"
    problems.append(f"{path.name}: an XML file that is neither an OSP configuration (<OspSystemStructure>) nor an "
                    f"SSP system structure (<ssd:SystemStructureDescription>): {what}{hint}")
    return None, None


def folder_scenario(path: Path) -> Path | None:
    """The configuration inside a folder, as libcosim accepts one: OspSystemStructure.xml or
    SystemStructure.ssd."""
    for name in ("OspSystemStructure.xml", "SystemStructure.ssd"):
        if (path / name).is_file():
            return path / name
    return None


__all__ = ["OSP", "SSD", "SSP", "TOML", "folder_scenario", "load_foreign", "sniff"]
