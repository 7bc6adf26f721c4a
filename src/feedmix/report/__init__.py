"""The wear comparison report: one self-contained HTML page, a Markdown twin and the figures as PNG.

:func:`render_report` (the pipeline's report node) turns a run's results, as loaded
through the run-folder catalog (:mod:`feedmix.pipeline.catalog`, which lists every input
and where it lives), into ``report.html`` (figures embedded as base64 PNG, inline CSS, no
script, no external requests), ``report.md`` and ``figures/*.png``.  The report formats; it
computes nothing, and it neither reads nor writes a run folder: the runner loads its inputs
through the catalog and stores what it returns (:func:`feedmix.pipeline.runner.build_report`
for ``feedmix report``).

Modules: :mod:`.build` (the run's results, sections, rendering), :mod:`.figures` (pure plotting),
:mod:`.style` (the one plotting style), :mod:`.document`, :mod:`.html`, :mod:`.markdown`.
"""

from .build import ReportInputError, render_report

__all__ = ["ReportInputError", "render_report"]
