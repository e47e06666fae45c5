"""Geometry presets shipped with upu_mb (TOML, mm/deg)."""
