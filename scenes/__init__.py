"""Scene templates and camera presets, installed as ``pipeline.scenes`` (see :mod:`pipeline.resources`)."""
