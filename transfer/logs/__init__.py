"""Robot logs: one schema, importers, validation (placeholder; full docs follow)."""
