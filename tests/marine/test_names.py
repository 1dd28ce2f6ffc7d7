"""No registered block has a parameter named like one of its ports: the FMU would declare two
variables of one name, and the no-FMI run reads a different one than the FMU run (found with
``thruster_bank``'s ``alpha``, issue 26). The build refuses such a block too (tests/core/test_build.py)."""
from __future__ import annotations

from components.core.block import param_specs
from components.registry import block_class, block_paths


def test_no_parameter_shares_a_name_with_a_port():
    clashes = {}
    for name in block_paths():
        cls = block_class(name)
        ports = {p.name for p in (*cls.INPUTS, *cls.OUTPUTS)}
        both = ports & {s.name for s in param_specs(cls.Params)}
        if both:
            clashes[name] = sorted(both)
    assert not clashes, clashes
