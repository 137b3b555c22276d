"""render: headless GLSL rendering of path-based surface detail (Bosch & Patow, section 5).

- :mod:`.context` the EGL context (llvmpipe without a GPU), :mod:`.mesh` meshes, UVs, tangent frames,
  UV scale and curvature, :mod:`.camera` orbit camera and light, :mod:`.program` GLSL assembly,
  :mod:`.detail` the encoded textures and the shader variant they call for, :mod:`.renderer` drawing
  and timing, :mod:`.image` / :mod:`.output` image and AOV files, :mod:`.benchmark` specialized vs
  generic vs a trivial shader.
- ``shaders/README.md`` describes how the fragment shader finds the visible point (Algorithms 1–3).
"""
