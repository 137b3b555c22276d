"""The CPU reference: the exact solid of ``docs/geometry.md`` (``encode/solid.py``) traced by rays in numpy,
independently of the shader, so the tests can hold one to the other.

- :mod:`.shading` rays in texture space, the nearest facet, shading and shadows (``trace``, ``shade``,
  ``shadowed``, ``surface_between``, ``reference_solid``);
- :mod:`.image` camera images of it: the march bisected at every crossing, heights, normals and feature ids per
  pixel (``reference``, ``plane_rays``, ``shadowed``).
"""
