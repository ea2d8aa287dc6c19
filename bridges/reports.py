"""Reports: the index of the executed figure notebooks, and the report on a user's packings.

``write_index`` builds ``reports/index.html`` (``make figures`` runs it after every
report); ``main_figure`` finds the figure of an executed notebook that stands for it.
"""

from bridges._index import main_figure, write_index

__all__ = ["main_figure", "write_index"]
