"""The project's one table: every tolerance, limit, texture code and default, so tests and docs can name them.

All lengths are in texture units (UV, one tile is [0,1]^2) unless a name says ``_PX`` (pixels) or
``_RAD`` (radians). Modules import these; none restates a value. The codes written into the textures
(relation kinds, flags, reference limits, the bit layout of an element's flags) are also the shader's:
``render/program.py`` generates ``generated_constants.glsl`` from :data:`SHADER_CONSTANTS`, so the GLSL
cannot drift from the encoder (``tests/render/test_render_format.py``). The vectorizer's own thresholds
(image reading, masks, fitting) stay beside its steps in ``vectorize/``.
"""

# --- paths.json validation -------------------------------------------------------------------------
#: UV coordinates of path points must lie in [UV_MIN, UV_MAX] (one tile plus a tile of margin).
UV_MIN = -1.0
UV_MAX = 2.0
#: profile offsets and heights must satisfy |x| <= PROFILE_MAX and |h| <= PROFILE_MAX.
PROFILE_MAX = 0.5
#: a profile end counts as "on the base surface" when |h| <= BASE_EPS.
BASE_EPS = 1e-9
#: a segment shorter than this is dropped (with a warning).
ZERO_LENGTH = 1e-9

# --- flattening and special geometries ---------------------------------------------------------------
#: a quadratic whose control point lies within this distance of its chord (and between its ends) is
#: stored as a line.
COLLINEAR_EPS = 1e-9
#: consecutive elements whose tangents differ by more than this angle form a corner.
CORNER_RAD = 1e-3
#: a path end lies "on" another element (a T junction) when its distance to that element's centreline is
#: at most this fraction of the other element's half-width.
T_JUNCTION_FRACTION = 0.25
#: outer corner extensions (miters) are limited to this many half-widths from the joint (as SVG's
#: stroke-miterlimit, in half-widths).
MITER_LIMIT = 4.0
#: two path ends closer than this are the same node.
NODE_EPS = 1e-7

# --- coverage ----------------------------------------------------------------------------------------
#: default antialiasing margin added to each element's half-width before coverage, in grid cells.
AA_MARGIN_CELLS = 0.5
#: quadratics are flattened into this many chords for coverage; the chord error is added to the radius.
COVERAGE_CHORDS = 8  # at least; more where the curvature needs them

# --- world-space paths (encode --mesh: encode/worldpaths.py) ------------------------------------------
#: a given point may lie at most this fraction of the mesh's bounding-box diagonal from its surface.
WORLD_OFF_SURFACE_REL = 0.01
#: samples along the surface between two given points are at most this many median edge lengths of the
#: mesh apart (midpoint subdivision, each midpoint projected: the path "follows the surface").
WORLD_SAMPLE_STEP_EDGES = 0.125
#: at most this many samples per world path (the step grows for very long paths).
WORLD_MAX_SAMPLES = 50_000
#: rounds of midpoint subdivision at most (2^WORLD_SUBDIVIDE_LEVELS samples between two given points).
WORLD_SUBDIVIDE_LEVELS = 24
#: default refit tolerance, UV: 0.5 px of a 1024 map (the vectorizer's default).
WORLD_FIT_TOL = 0.5 / 1024
#: warn when the UV scale under a path varies by more than this factor along it.
WORLD_SCALE_WARN_RATIO = 2.0
#: vertices closer than this fraction of the bounding-box diagonal are one surface point (seams
#: duplicate vertices with different UVs).
WORLD_WELD_REL = 1e-7
#: a shared edge is a seam when its ends' UVs differ by more than this between its two faces.
WORLD_SEAM_UV_EPS = 1e-6
#: bisection steps that locate a seam crossing between two samples (2^-40 of the sample spacing).
WORLD_SEAM_BISECT_STEPS = 40
#: an open end at an oblique seam crossing is carried past the seam by at most this many half-widths.
WORLD_SEAM_EXTEND_MAX = 4.0
#: a quadratic is tried on runs of at most this many samples (lines on any run).
WORLD_QUAD_MAX_POINTS = 4096

# --- SVG input (encode/svg.py) --------------------------------------------------------------------------
#: built-in profile and ``data-depth`` (a fraction of the width) of a stroke that names none.
SVG_DEFAULT_PROFILE = "v"
SVG_DEFAULT_DEPTH = 0.5
#: stroke width when none is given, as a fraction of the viewBox width.
SVG_DEFAULT_WIDTH_FRACTION = 0.01
#: most distance, UV, between a cubic or arc and the quadratics that replace it.
SVG_TOLERANCE = 1e-4
#: most quadratics one cubic or arc may become (only a tiny tolerance reaches it; a warning says so).
SVG_MAX_PIECES = 4096
#: UV coordinates (and arc radii) beyond this are rejected before curve splitting (paths.json allows [-1, 2]).
SVG_FAR = 1e6

# --- packing (encode/pack.py) ---------------------------------------------------------------------------
#: chord pairs closer to parallel than this (|sin| of their angle) are not a crossing: their intersection is
#: numerically meaningless (collinear pieces of two paths would otherwise be flagged at random)
CROSSING_MIN_SIN = 1e-9

# --- the CPU reference (encode/solid.py) ----------------------------------------------------------------
#: a point this far below the base (texture units) is inside a profile's mouth, not on the base surface.
SOLID_MOUTH_EPS = 1e-12

# --- codes and limits of the textures (docs/format.md); the shader's copies are generated from these -----
#: profile_ref + REF_LIMIT * material_ref < 2^24 (exact in float32)
REF_LIMIT = 65536
#: material texels (two per material)
MATERIAL_LIMIT = 256
#: perturbation texels (12 bits in the element flags): also the mask of that field
PERTURBATION_LIMIT = 4095
#: points of a profile: the shader names a boundary's facet by its profile edge below 4091 (detail_csg.glsl's
#: facet codes, whose kinds from 4091 on are the other facets)
PROFILE_POINT_LIMIT = 4090
#: grid cell flags (the cell's alpha channel)
CELL_ISOLATED, CELL_MULTI, CELL_SPECIAL, CELL_CROSSING, CELL_QUAD = 1, 2, 4, 8, 16
#: element flags (first texel's red channel): bits 0-1, then q1, q2 (5 bits each) and the perturbation
EL_QUAD, EL_CAP = 1, 2
EL_Q1_SHIFT, EL_Q2_SHIFT, EL_PERT_SHIFT = 2, 7, 12
#: a relation q (5 bits) is ``side | kind << REL_KIND_SHIFT | end << REL_END_SHIFT``
REL_MASK = 31
REL_KIND_SHIFT, REL_END_SHIFT = 2, 4
#: relation kinds
REL_NONE, REL_CORNER, REL_TJUNCTION, REL_CAP = 0, 1, 2, 3
#: relation sides
SIDE_NONE, SIDE_LEFT, SIDE_RIGHT, SIDE_BOTH = 0, 1, 2, 3

#: --aa's far views (docs/geometry.md "Far views"): the footprint, the geometric mean of its sides in grid
#: cells, where the footprint's statistics start to be blended in; the renderer leaves their code out of a
#: frame whose footprints' longer sides all stay below it (``render.renderer.footprint_cells_bound``)
FAR_BLEND_START = 0.9
#: ... and from where they alone shade (the exact walk skipped); on a GL that masks branches the renderer
#: draws those fragments first with a program of the far colour alone (the far pass) where some footprint
#: of the view can reach it
FAR_BLEND_FULL = 1.5
#: ... where at least this share of the mesh's area on screen is estimated to reach FAR_BLEND_FULL
#: (``render.renderer.footprint_cells_share``; below it the pass's own draw costs more than it skips)
FAR_PASS_MIN_SHARE = 0.5

#: every name above the shader sees, as ``const int NAME = value;`` (``const float`` for a float) in
#: ``generated_constants.glsl``
SHADER_CONSTANTS = (
    "REF_LIMIT", "PERTURBATION_LIMIT", "FAR_BLEND_START", "FAR_BLEND_FULL",
    "CELL_ISOLATED", "CELL_MULTI", "CELL_SPECIAL", "CELL_CROSSING", "CELL_QUAD",
    "EL_QUAD", "EL_CAP", "EL_Q1_SHIFT", "EL_Q2_SHIFT", "EL_PERT_SHIFT",
    "REL_MASK", "REL_KIND_SHIFT", "REL_END_SHIFT",
    "REL_NONE", "REL_CORNER", "REL_TJUNCTION", "REL_CAP",
    "SIDE_NONE", "SIDE_LEFT", "SIDE_RIGHT", "SIDE_BOTH",
)

# --- defaults of the commands (render, turntable, compare, bench) ----------------------------------------
#: --view: azimuth and elevation in degrees, distance in bounding radii of the model
DEFAULT_VIEW = (30.0, 35.0, 2.5)
#: --light: azimuth and elevation in degrees
DEFAULT_LIGHT = (60.0, 50.0)
#: --fov: vertical field of view, degrees
DEFAULT_FOV = 35.0
#: --aa's supersamples where CSG is needed (``--aa --samples N`` overrides; CONFIG_AA_SAMPLES in the GLSL)
DEFAULT_AA_SAMPLES = 4
#: --aa's multisampled coverage of the outline and chart edges, samples per pixel (render/renderer.py; the
#: GPU's usual 4x, llvmpipe's most)
DEFAULT_COVERAGE_SAMPLES = 4
#: the empty pass (render/renderer.py, RenderOptions.empty_pass): drawn where at least this share of the
#: grid's cells holds no element, point sampling / --aa. Measured on llvmpipe (A/B in one process, 128²,
#: four views): the bricks (0.40 of their cells empty) point sampling 0.98-1.08x, --aa 0.90-0.97x; scenes
#: of 0.62-0.89 empty cells point sampling 0.34-1.05x, --aa 0.46-1.0x
EMPTY_PASS_MIN_SHARE = {"point": 0.5, "aa": 0.25}
#: samples per pixel of the converged reference that comparisons and the bench measure against
REFERENCE_SAMPLES = 64
#: the bench's views, ``name -> (azimuth, elevation, distance in bounding radii)``
BENCH_VIEWS = {"close": (20.0, 55.0, 0.55), "middle": (30.0, 40.0, 1.5), "far": (30.0, 35.0, 5.0),
               "grazing": (30.0, 8.0, 1.5)}
