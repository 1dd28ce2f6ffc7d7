"""Generic blocks: vector saturation, first-order lag, gain, sum, signal sources, a file table source.

``BLOCKS`` maps registry names (FMU file stems) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "saturation_1": "components.generic.saturation:Saturation1",
    "saturation_3": "components.generic.saturation:Saturation3",
    "saturation_6": "components.generic.saturation:Saturation6",
    "lag": "components.generic.linear:Lag",
    "gain": "components.generic.linear:Gain",
    "sum": "components.generic.linear:Sum",
    "constant": "components.generic.sources:Constant",
    "step": "components.generic.sources:Step",
    "sine": "components.generic.sources:Sine",
    "table_4": "components.generic.sources:Table4",
    "table_8": "components.generic.sources:Table8",
    "table_16": "components.generic.sources:Table16",
    "table": "components.generic.table:Table",
    "fault": "components.generic.testing:Fault",
}
