"""jsph: differentiable incompressible SPH with rigid bodies in JAX.

With ``JSPH_KEEP_BUFFERS=1`` in the environment, importing the package makes glibc keep XLA:CPU's
large freed buffers for reuse (:func:`jsph.allocator.keep_large_buffers`); by default malloc is
left as it is.
"""

import os

from jsph.allocator import keep_large_buffers

ALLOCATOR_TUNED = keep_large_buffers() if os.environ.get("JSPH_KEEP_BUFFERS") == "1" else False
