"""Example run configs, installed as ``pipeline.configs`` (see :mod:`pipeline.resources`);
``demo.yaml`` is the default."""
