"""Run orchestration below the CLI: start, resume, study and verify runs (any entry point)."""
