"""Batch jobs: the render plan, worker processes, resume, progress."""
