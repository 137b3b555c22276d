"""The browser viewer (``path-detail view``): ``export`` builds the page's files (the manifest, the textures'
binary, the glTF mesh, the GLSL ES 3.00 sources and the static page with the three.js material), ``server``
serves exactly those files on 127.0.0.1."""

__all__ = ["export", "server"]
