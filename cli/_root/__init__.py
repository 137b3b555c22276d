"""path-detail: path-based surface detail (Bosch & Patow, "Real-Time Path-Based Surface Detail").

Subpackages: ``encode`` (paths.json model and the grid/data textures), ``vectorize`` (displacement map to
paths), ``render`` (headless GLSL renderer), ``cli`` (the ``path-detail`` command).
"""

__version__ = "0.1.0"
