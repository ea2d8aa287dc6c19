"""Reports: the index of the executed figure notebooks, and the report on a user's packings.

``write_index`` builds ``reports/index.html`` (``make figures`` runs it after every
report); ``main_figure`` finds the figure of an executed notebook that stands for it;
``packing_report`` runs the paper's figures and fits on packings or scans a user brings
(the ``bridges report`` command).
"""

from bridges._index import main_figure, write_index
from bridges._user_report import UserReport, packing_report

__all__ = ["UserReport", "main_figure", "packing_report", "write_index"]
