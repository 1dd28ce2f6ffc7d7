"""Replacement FMUs for the swap tests, derived from built ones by editing modelDescription.xml.

The swap check reads only the XML, so a copy of a built FMU with an edited description stands in
for "another tool's export with a different interface". Such a copy must never be *run*: its
binary and resources still implement the original model.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Callable


def derive_fmu(src: Path, dst: Path, edit: Callable[[ET.Element], None]) -> Path:
    """Copy ``src`` to ``dst`` with ``edit(root)`` applied to its modelDescription.xml."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                edit(root)
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
            zout.writestr(item, data)
    return dst


def variable(root: ET.Element, name: str) -> ET.Element:
    for sv in root.find("ModelVariables"):
        if sv.get("name") == name:
            return sv
    raise KeyError(f"no variable {name!r} in the model description")


def index_of(root: ET.Element, name: str) -> int:
    """1-based index of a variable (FMI 2 ModelStructure refers to variables by it)."""
    for i, sv in enumerate(root.find("ModelVariables")):
        if sv.get("name") == name:
            return i + 1
    raise KeyError(f"no variable {name!r} in the model description")


def set_output_dependencies(root: ET.Element, output: str, inputs: list[str]) -> None:
    idx = index_of(root, output)
    for u in root.find("ModelStructure/Outputs"):
        if int(u.get("index")) == idx:
            u.set("dependencies", " ".join(str(index_of(root, i)) for i in inputs))
            u.set("dependenciesKind", " ".join("dependent" for _ in inputs))
            return
    raise KeyError(f"{output!r} is not listed in ModelStructure/Outputs")
