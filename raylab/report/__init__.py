"""Reports derived from a run folder's files alone (docs/results.md): ``report.html``, its
figures as PNG and SVG, and the results index.

:func:`write_report` reads ``table.json``, ``provenance.json``, ``config.resolved.json`` and the
variants' images of one run folder (never the configs or the renderer), so ``raylab report
RUN_DIR`` can rebuild a report at any time; :func:`write_index` lists the latest run of every
experiment under a results folder. Modules: :mod:`~raylab.report.run` (reading and checking a
run folder), :mod:`~raylab.report.page` (the report), :mod:`~raylab.report.index`,
:mod:`~raylab.report.figures` and :mod:`~raylab.report.analyses` (matplotlib figures),
:mod:`~raylab.report.labels` (point labels without overlap), :mod:`~raylab.report.html`.
"""

from __future__ import annotations

from raylab.report.index import find_runs, latest_runs, write_index
from raylab.report.page import write_report
from raylab.report.run import RunFormatError, error_metric, metric_label

__all__ = ["RunFormatError", "error_metric", "find_runs", "latest_runs", "metric_label", "write_index",
           "write_report"]
