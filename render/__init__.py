"""render: headless GLSL rendering of path-based surface detail (Bosch & Patow, section 5).

Modules and what they export (import from the module; the packages import nothing):

- the renderer core: :mod:`.context` the EGL context (``get_context``, ``create_context``; llvmpipe without a
  GPU), :mod:`.program` GLSL assembly (``assemble``, ``build_program``), :mod:`.mesh` meshes, UVs, tangent
  frames, UV scale and curvature (``load_mesh``, ``MeshData``), :mod:`.camera` orbit camera and light
  (``orbit_camera``, ``Camera``, ``parse_view``, ``parse_light``), :mod:`.detail` the encoded textures and
  the shader variant they call for (``load_detail``, ``Detail``, ``variant_defines``), :mod:`.renderer`
  drawing and the one timing loop (``Renderer``, ``RenderOptions``, ``Frame``, ``time_frames``),
  :mod:`.image` / :mod:`.output` image and AOV files (``write_image``, ``write_color``, ``write_aov``);
- built on the core: :mod:`.compare` side by side with time, memory and FLIP (``MethodSet``, ``compare``,
  ``write_comparison``), :mod:`.turntable` orbits as MP4/GIF/PNG (``turntable``);
- :mod:`.baselines` relief mapping and the displaced mesh; :mod:`.reference` the CPU reference;
  :mod:`.bench` ``path-detail bench`` and its profile.

``shaders/README.md`` describes the GLSL files and how the fragment shader finds the visible point.
"""
