"""render: headless GLSL rendering of path-based surface detail (Bosch & Patow, section 5).

Modules and what they export (import from the module; this package imports nothing):

- the renderer: :mod:`.context` the EGL context (``get_context``, ``create_context``; llvmpipe without a
  GPU), :mod:`.program` GLSL assembly (``assemble``, ``build_program``), :mod:`.mesh` meshes, UVs, tangent
  frames, UV scale and curvature (``load_mesh``, ``MeshData``), :mod:`.camera` orbit camera and light
  (``orbit_camera``, ``Camera``, ``parse_view``, ``parse_light``), :mod:`.detail` the encoded textures and
  the shader variant they call for (``load_detail``, ``Detail``, ``variant_defines``), :mod:`.renderer`
  drawing and timing (``Renderer``, ``RenderOptions``, ``Frame``, ``time_frames``), :mod:`.image` /
  :mod:`.output` image and AOV files (``write_image``, ``write_color``, ``write_aov``);
- the baselines: :mod:`.relief` relief mapping (``relief_maps``, ``ReliefRenderer``),
  :mod:`.geometry_baseline` the displaced-mesh baseline (``render_geometry``);
- comparisons and animation: :mod:`.compare` side by side with time, memory and FLIP (``MethodSet``,
  ``compare``, ``write_comparison``), :mod:`.turntable` orbits as MP4/GIF/PNG (``turntable``);
- the CPU reference: :mod:`.reference` rays through ``encode.solid`` (``trace``, ``shade``),
  :mod:`.reference_image` its camera images (``reference``);
- the bench: :mod:`.bench_suite` ``path-detail bench`` (``run_bench``, ``BenchConfig``),
  :mod:`.bench_report` its markdown and plots, :mod:`.profile` ``bench --profile`` (``run_profile``),
  :mod:`.benchmark` specialized vs generic vs a trivial shader.

``shaders/README.md`` describes the GLSL files and how the fragment shader finds the visible point.
"""
