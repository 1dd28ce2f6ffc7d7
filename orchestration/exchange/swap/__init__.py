"""``--swap``: the report and the whole-loop effect of replacing a component's FMU (report), and the
per-component interface diff (diff)."""
