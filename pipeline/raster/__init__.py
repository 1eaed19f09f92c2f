"""Pixels in memory: sRGB encoding, OpenImageIO buffers, text and composition (no files:
those are :mod:`pipeline.outputs.images`). Below the renderer, which labels its frames with them."""
