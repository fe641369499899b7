"""SSP 1.0 names shared by the reader and the writer."""
from __future__ import annotations

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
OSP_ANNOTATION = "com.opensimulationplatform"
OMS_ANNOTATION = "org.openmodelica"  # OMSimulator's: it needs the root system's master and step
PARAMETER_SET = "initial"
FAULT_BLOCK = "FaultBlock"
FAULT_BLOCK_EVENTS = 4
FAULT_BLOCK_UNIT = "N.m"
SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter")
XML_TYPES = ("Real", "Integer", "Boolean", "String")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def q(tag: str) -> str:
    """``ssd:Component`` -> ``{namespace}Component`` (ElementTree's qualified name)."""
    p, local = tag.split(":")
    return f"{{{NS[p]}}}{local}"
