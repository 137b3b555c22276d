"""The path-detail command line: :mod:`.main` (``main``, the ``path-detail`` entry point) and one module per
command, each with ``register(app)``: :mod:`.vectorize_cmd`, :mod:`.encode_cmd`, :mod:`.render_cmd`,
:mod:`.bench_cmd`, :mod:`.demo_cmd`; :mod:`.common` the shared plumbing (``handles_errors``,
``atomic_output``, ``write_report``, ``progress``); :mod:`.material_detail` detail from an MTL's
displacement map. Nothing imports this package.
"""
