"""Everything that touches an FMU file or library: model descriptions, variable types, safe extraction, the loader, instances, call paths and Model Exchange stepping."""
