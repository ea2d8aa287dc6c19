"""The report on a user's packings: ``packing_report`` runs the paper's figures and fits on
packings, dumps or scans a user brings (the ``bridges report`` command). The index of the
paper's executed figure reports is :func:`bridges.paper.write_index`.
"""

from bridges._user_report import UserReport, packing_report

__all__ = ["UserReport", "packing_report"]
