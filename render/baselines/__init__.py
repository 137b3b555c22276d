"""The baselines the method is measured against, drawn on the same camera, light and shading.

- :mod:`.relief` relief mapping (Policarpo et al.): the scene's exact solid rasterized to mip-mapped height,
  normal and material maps, searched per pixel (``relief_maps``, ``ReliefMaps``, ``ReliefRenderer``,
  ``ReliefOptions``, ``mip_chain_texels``); ``shaders/relief.glsl``;
- :mod:`.geometry` the height map displaced into real triangles and shadow-mapped (``render_geometry``,
  ``displaced_mesh``, ``GeometryRenderer``); ``shaders/geometry.glsl``.

Both share the path renderer's vertex stage (``shaders/vertex.glsl``) and shading (``shaders/shading.glsl``).
"""
