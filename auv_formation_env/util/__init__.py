"""Process-level helpers with no simulation in them: atomic file writes and memory settings."""
