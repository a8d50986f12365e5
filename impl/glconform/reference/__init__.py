"""The spec-exact reference implementation.

Rules: GL 2.1 section 2.14.1 (lighting, in eye space, per vertex; per fragment as a scene option), GL 4.6 sections
13.7 (clipping), 14.5.1 (diamond-exit lines, half-open, (eps, eps^2) perturbation), 14.6.1 (triangles: point sampling
with a tie rule for centres exactly on edges). Window x, y are snapped to 2^-subpixel_bits. Images are RGBA8 with
row 0 at the bottom (GL's origin); files are written top-down by glconform.imagefile. It imports glconform.scene only
(and numba, for the compiled kernels that draw every scene not lit per fragment: reference.kernels).
Where GL 2.1 admits two readings (the spot cone test, 0^0), `Reading` chooses; `cone_alternatives` gives the
renderings a float32 implementation may produce for vertices on a spot cone.
"""

from .admissible import cone_alternatives
from .lighting import DEFAULT_READING, Reading
from .renderer import DEFAULT_SUBPIXEL_BITS, render

__all__ = ["render", "DEFAULT_SUBPIXEL_BITS", "Reading", "DEFAULT_READING", "cone_alternatives"]
