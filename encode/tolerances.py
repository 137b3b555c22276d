"""Every epsilon of the project in one place, so tests and docs can name them.

All lengths are in texture units (UV, one tile is [0,1]^2) unless a name says ``_PX`` (pixels) or
``_RAD`` (radians).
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
