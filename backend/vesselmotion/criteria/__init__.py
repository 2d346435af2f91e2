"""Alarm rules: presets, windows and the alarm state machine (pure)."""
