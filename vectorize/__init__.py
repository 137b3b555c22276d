"""The vectorizer: a displacement map -> paths.json (lines, quadratics, profiles, materials).

Entry points: :func:`path_detail.vectorize.pipeline.vectorize_file` and
:func:`~path_detail.vectorize.pipeline.vectorize_heights`; the command is ``path-detail vectorize``.
See ``vectorize/README.md`` for the steps, the choices made and the measured accuracy.
"""
