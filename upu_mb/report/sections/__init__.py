"""Report sections, one module per topic (see :mod:`upu_mb.report.sections._base` for the protocol)."""
