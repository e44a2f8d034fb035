"""The interface of a built FMU as comparable data: its modelDescription's variables and structure.

``python tests/fmu_interface.py BUILD_DIR`` writes ``tests/data/fmu/default_interface.json`` from
the FMUs in BUILD_DIR (``freeswing build --out BUILD_DIR``): rerun it in the commit that changes
the default FMUs' variables on purpose, and say why in that commit.
"""

import hashlib
import json
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

REFERENCE = Path(__file__).resolve().parent / "data" / "fmu" / "default_interface.json"
MODELS = ("FreeFloatingManipulator", "SwingFailureController")


def interface(fmu) -> dict:
    """description, sha256 of ``<ModelVariables>`` + ``<ModelStructure>``, and one line per variable."""
    root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    text = b"".join(ET.tostring(root.find(t)) for t in ("ModelVariables", "ModelStructure"))
    rows = [
        " ".join(
            str(x)
            for x in (
                v.get("name"),
                v.get("valueReference"),
                v.get("causality"),
                v.get("variability"),
                v.get("initial"),
                v[0].tag,
                v[0].get("start"),
            )
        )
        for v in root.find("ModelVariables")
    ]
    return dict(description=root.get("description"), sha256=hashlib.sha256(text).hexdigest(), variables=rows)


if __name__ == "__main__":
    build = Path(sys.argv[1])
    data = {m: interface(build / f"{m}.fmu") for m in MODELS}
    REFERENCE.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {REFERENCE}")
