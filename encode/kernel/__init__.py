"""kernel: the mathematics every stage shares, written once (encode, vectorize and render import it).

Modules and what they export (import from the module; this package imports nothing):

- :mod:`.curves` lines and quadratic Béziers: ``quad_point``, ``quad_derivative``, ``quad_tangent``,
  ``quad_nearest``, ``line_nearest``, ``nearest``, ``quad_length``, ``lengths``, ``quad_length_to``,
  ``quad_split``, ``segment_distance``, ``polyline_distance``, ``cubic_to_quads``, ``arc_to_quads``;
- :mod:`.fit` lines and quadratics through points: ``fit_quad``, ``line_error``, ``greedy_cover``;
- :mod:`.perturb` perturbations σ(s): ``scale``, ``max_scale``, ``restrict``;
- :mod:`.colour` sRGB: ``srgb_to_linear``, ``linear_to_srgb``;
- :mod:`.meshes` mesh helpers: ``weld``, ``face_uv_derivatives``, ``face_uv_scale``, ``xatlas_uv``;
- :mod:`.images` the one image reader: ``open_image``, ``read_pixels``.
"""
