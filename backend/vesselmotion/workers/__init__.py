"""Celery app and thin tasks that call the layers above (vision, motion, ingest, db)."""
