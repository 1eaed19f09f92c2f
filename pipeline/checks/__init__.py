"""Stage 7: image-diff checks: OpenImageIO metrics, difference images, HTML reports, goldens and
the pytest plugin."""
