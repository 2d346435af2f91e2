"""Readers and writers of the public interchange formats of ../shared/formats.md."""
