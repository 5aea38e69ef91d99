"""Figures (matplotlib, no pyplot state) and 3-D views (pyvista)."""
