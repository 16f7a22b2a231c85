"""Self-contained HTML reports of humoc result folders (``humoc report``)."""

from humoc.report.animation import marker_cloud, stick_figure, with_markers
from humoc.report.page import PARTS, build_report, find_result_folders, write_report
from humoc.report.sections import SECTION_BUILDERS, ResultFolder
from humoc.report.step import ReportSettings, report_file

__all__ = [
    "PARTS",
    "SECTION_BUILDERS",
    "ReportSettings",
    "ResultFolder",
    "build_report",
    "find_result_folders",
    "marker_cloud",
    "report_file",
    "stick_figure",
    "with_markers",
    "write_report",
]
