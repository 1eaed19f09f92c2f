"""The largest inputs the tool accepts, each named in the error that refuses more.

They bound what one config or file can make the tool allocate or compute, so that a typo
(``frames: 1000000000``, ``fps: 1e12``) or a hostile file (a YAML alias bomb, a 200000-pixel-wide
image) gets a one-line refusal instead of a machine that swaps for minutes. Each is far above
what a real clip needs.
"""

from __future__ import annotations

CONFIG_BYTES = 1 << 20  # a config file (real ones are about a kilobyte)
YAML_NODES = 10_000  # values in a config once aliases are expanded (real ones have about 100)
YAML_DEPTH = 64  # nesting of a config's mappings and lists
FRAMES = 1_000_000  # output frames of a run, and any frame number (9 hours at 30 fps)
WARP_KEYS = 10_000  # keys of one warp
SWEEP_POINTS = 1_000  # clips one config's sweep makes
CHECK_FRAMES = 1_000  # frames of one golden check
IMAGE_SIDE = 16_384  # pixels, either way, of a rendered or compared image
IMAGE_PIXELS = 1 << 26  # pixels of one image (67 M: 8K UHD is 33 M)
SAMPLES = (1 << 32) - 1  # pixels x spp of one render call: Dr.Jit indexes its wavefront with 32 bits
SEED = (1 << 31) - FRAMES  # a base seed (frame j renders with seed + j, a 32-bit integer in Mitsuba)
JOINTS = (
    10_000  # joints of one skeleton, a BVH's or an ASF's bones (a full body with fingers and face has a few hundred)
)
MOTION_VALUE = 1e6  # the magnitude of any value in a motion file (degrees, or length units: 1e6 inches is 25 km)
