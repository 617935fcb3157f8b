"""CLI command modules; each exposes ``register(app)`` (see :mod:`lfdkit.cli`)."""
