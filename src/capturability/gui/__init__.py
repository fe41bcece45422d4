"""Interactive capture-region explorer in the browser (Panel + Bokeh server).

Start it with ``capturability gui`` or :func:`capturability.gui.server.serve`. The
session logic is in :mod:`capturability.gui.engine` (no GUI imports), the page in
:mod:`capturability.gui.app`.
"""
