"""Run configs: YAML with line numbers, pydantic models, overrides, data paths."""
