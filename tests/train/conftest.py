"""The training tests use the session-wide ``gemma_base`` fixture of ``tests/conftest.py`` (one load
of the packaged Gemma 3 270M in transformers per session, shared with the backend tests)."""
