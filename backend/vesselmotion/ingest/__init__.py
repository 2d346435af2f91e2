"""Frame sources with real timestamps, and the measuring pipeline (vision + motion)."""
