"""Interactive views that work offline: a 3D view of bridges for notebooks and HTML reports.

``bridge_viewer(packing, bridges)`` returns a :class:`BridgeViewer`, shown inline by
Jupyter and kept by nbconvert; ``.save(path)`` writes it as a page of its own.
"""

from bridges._viewer import BridgeViewer, bridge_viewer

__all__ = ["BridgeViewer", "bridge_viewer"]
