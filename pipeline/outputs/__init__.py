"""Stage 6: files users keep: joint tables, images, videos, figures, manifests."""
