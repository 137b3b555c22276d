"""encode: the two contracts (paths.json, the encoded textures) and the encoder between them (paper §4).

Modules and what they export (import from the module; this package imports nothing, so
``path_detail.encode.errors`` and ``.tolerances`` stay cheap for every stage):

- :mod:`.paths` the paths.json model: ``load_scene``, ``parse_scene``, ``Scene``, ``LoadedScene``,
  ``json_schema`` (written to ``paths.schema.json``);
- :mod:`.svg` SVG input: ``read_svg``, ``svg_to_document``; :mod:`.worldpaths` paths drawn in 3D on a mesh:
  ``load_world_scene``, ``parse_world_scene``; :mod:`.meshfile` mesh files: ``read_trimesh``, ``file_uv``;
- :mod:`.encoder` scene → textures: ``encode_file``, ``encode_scene``, ``load_any``, ``EncodeResult``;
  its steps :mod:`.elements` (``flatten``: elements and relations), :mod:`.grid` (``cover``),
  :mod:`.priorities` (cell lists, q1/q2), :mod:`.pack` (the texel layout);
- :mod:`.exr` the texture file: ``write_encoded``, ``read_encoded``, ``Encoded``; :mod:`.decode` its
  decoder for tests and tools: ``decode``;
- :mod:`.solid` the exact solid of ``docs/geometry.md`` (the CPU reference): ``Solid``, ``height_map``;
- :mod:`.bake` that solid baked for other engines (``path-detail bake``): ``bake``, ``normal_map``,
  ``write_height``, ``write_normal``, ``write_material``;
- :mod:`.kernel` the mathematics every stage shares (curves, fitting, perturbations, sRGB, mesh helpers,
  the image reader; its ``__init__`` lists them);
- :mod:`.errors` the one error hierarchy (``InputError``, ``ContextError``, ``ShaderError``, …);
  :mod:`.tolerances` the one table of tolerances, limits, texture codes and defaults.
"""
