"""``fjr report``: every stage of the workflow on one robot, as one HTML page and a Markdown file.

::

    build.py     ReportInputs -> build_report(): the stages in data-flow order, timed
    stages.py    robot and assumptions, verify, the paper's comparison, the generated C
    tuning.py    the gain tuning (PBC-LSE and PBC on the same study)
    document.py  the document model (sections, paragraphs, tables, images) and its writers

The report sits on top of the three branches (verify, sim -> tune, codegen) and only calls
them through their package faces.
"""

from fjr_symbolic.report.build import ReportInputs, build_report

__all__ = ["ReportInputs", "build_report"]
