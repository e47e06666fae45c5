"""``upu-mb report``: the reproduction and design report of a geometry as a self-contained web page.

Entry point: :func:`build_report` (orchestration, cache and atomic output in
:mod:`upu_mb.report.build`); one module per topic in :mod:`upu_mb.report.sections`; HTML helpers in
:mod:`upu_mb.report.html`. See docs/report.md.
"""

from upu_mb.report.build import ReportResult, build_report

__all__ = ["ReportResult", "build_report"]
