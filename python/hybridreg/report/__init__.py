"""The HTML report of a registration (:func:`write_report`) and the page helpers it shares."""

from hybridreg.report.page import write_report

__all__ = ["write_report"]
